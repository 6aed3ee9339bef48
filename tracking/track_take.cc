#include "tracking/track_take.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "tracking/lips.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

char StatusLetter(const MarkerFlags& f, int v) {
  const auto sv = static_cast<size_t>(v);
  if (!f.predicted[sv]) return '-';
  if (f.ambiguous[sv]) return 'a';
  switch (f.detection[sv]) {
    case BeadStatus::kFound:
      return 'o';
    case BeadStatus::kOutside:
      return 'x';
    case BeadStatus::kNoContrast:
      return 'c';
    case BeadStatus::kNotFound:
      return 'h';
    case BeadStatus::kBadFit:
      return 'b';
  }
  return '?';
}

void AppendNumber(std::string& s, double v, int decimals) {
  s += ',';
  if (!std::isfinite(v)) return;  // empty cell
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  s += buf;
}

}  // namespace

FrameRecord MakeFrameRecord(const TrackedFrame& t) {
  FrameRecord r;
  r.frame = t.frame;
  r.quality = t.quality;
  r.markers.resize(t.flags.size());
  for (size_t i = 0; i < t.flags.size(); ++i) {
    MarkerRecord& m = r.markers[i];
    const MarkerPoint& p = t.geometry.markers[i];
    m.flag = {StatusLetter(t.flags[i], 0), StatusLetter(t.flags[i], 1)};
    if (t.flags[i].inconsistent) m.flag += 'i';
    if (p.valid) m.residual_px = p.residual_px;
    if (p.valid && t.geometry.head_valid) {
      m.valid = true;
      m.head_mm = p.head_mm;
    }
  }
  if (t.geometry.jaw_valid) {
    r.incisor_head_mm = t.geometry.incisor_head_mm;
    r.jaw_hei_mm = t.geometry.jaw_hei_mm;
    r.jaw_adv_mm = t.geometry.jaw_adv_mm;
    r.incisor_source = IncisorSource::kSplint;
  }
  return r;
}

const char* IncisorSourceName(IncisorSource source) {
  switch (source) {
    case IncisorSource::kNone:
      return "";
    case IncisorSource::kSplint:
      return "splint";
    case IncisorSource::kPredicted:
      return "predicted";
  }
  return "";
}

std::vector<FrameRecord> TrackTake(const FrameReader& next_frame,
                                   const std::array<calib::ViewCamera, 2>& cameras,
                                   const std::array<cv::Rect, 2>& regions,
                                   const TrackingLayout& layout, const TrackTakeOptions& options,
                                   const std::function<void(int64_t)>& progress,
                                   const std::function<void()>& check_cancelled) {
  Tracker tracker(cameras, regions, layout, options.initial_world_from_head, options.tracker);
  if (!options.initial_images.empty()) tracker.SetInitialImages(options.initial_images);
  std::vector<FrameRecord> records;
  LipResult previous_lips;
  bool have_previous_lips = false;
  int64_t frame = 0;
  cv::Mat bgr;
  for (;;) {
    if (check_cancelled) check_cancelled();
    if (!next_frame(frame, bgr)) break;
    const TrackedFrame& tracked = tracker.Track(frame, bgr);
    records.push_back(MakeFrameRecord(tracked));
    if (options.lips) {
      LipRecord& lips = records.back().lips.emplace();
      if (!tracked.geometry.head_valid) {
        lips.flag = "no head frame";
        have_previous_lips = false;
      } else {
        LipResult result =
            MeasureLips(bgr, cameras, regions, tracked.geometry.world_from_head, *options.lips,
                        have_previous_lips ? &previous_lips : nullptr);
        have_previous_lips = result.status == LipStatus::kOk;
        if (result.status != LipStatus::kOk) {
          lips.flag = std::string(LipStatusName(result.status)) + ": " + result.message;
        } else {
          lips.pro_top_mm = result.pro_top;
          lips.lip_hei_mm = result.lip_hei;
          lips.lip_wid_mm = result.lip_wid;
          // Closed lips show no contact line: the inner points are placed, not seen, and
          // LipTop (the upper lip's lower edge) is not measured.
          if (result.inner_observed) {
            lips.lip_top_mm = result.lip_top;
          } else {
            lips.flag = "closed: inner contour not seen, LipTop not measured";
          }
          lips.control_points_mm.assign(result.points_head.begin(), result.points_head.end());
          previous_lips = std::move(result);
        }
      }
    }
    if (progress) progress(static_cast<int64_t>(records.size()));
  }
  return records;
}

std::string FrameRecordsToCsv(const TrackingLayout& layout,
                              const std::vector<FrameRecord>& records) {
  std::string s =
      "frame,head_valid,jaw_valid,missing,ambiguous,inconsistent,triangulation_rms_px,"
      "triangulation_max_px,head_fit_rms_mm,jaw_fit_rms_mm,incisor_x_mm,incisor_y_mm,"
      "incisor_z_mm,JawHei,JawAdv,incisor_source,ProTop,LipHei,LipTop,LipWid,lips_flag";
  for (const MarkerSpec& m : layout.markers) {
    for (const char* c : {"_x_mm", "_y_mm", "_z_mm", "_residual_px", "_flag"})
      s += "," + m.name + c;
  }
  for (int i = 0; i < 30; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "lip%02d", i + 1);
    for (const char* c : {"_x_mm", "_y_mm", "_z_mm"}) s += std::string(",") + name + c;
  }
  s += '\n';
  for (const FrameRecord& r : records) {
    ARTIFACE_CHECK(r.markers.size() == layout.markers.size());
    const FrameQuality& q = r.quality;
    s += std::to_string(r.frame);
    s += q.head_valid ? ",1" : ",0";
    s += q.jaw_valid ? ",1" : ",0";
    s += "," + std::to_string(q.missing) + "," + std::to_string(q.ambiguous) + "," +
         std::to_string(q.inconsistent);
    AppendNumber(s, q.rms_triangulation_residual_px, 4);
    AppendNumber(s, q.max_triangulation_residual_px, 4);
    AppendNumber(s, q.head_fit_rms_mm, 4);
    AppendNumber(s, q.jaw_fit_rms_mm, 4);
    for (int k = 0; k < 3; ++k) AppendNumber(s, r.incisor_head_mm[k], 4);
    AppendNumber(s, r.jaw_hei_mm, 4);
    AppendNumber(s, r.jaw_adv_mm, 4);
    s += ',';
    s += IncisorSourceName(r.incisor_source);
    LipRecord untracked;
    untracked.flag = "not_tracked";
    const LipRecord& lips = r.lips ? *r.lips : untracked;
    AppendNumber(s, lips.pro_top_mm, 4);
    AppendNumber(s, lips.lip_hei_mm, 4);
    AppendNumber(s, lips.lip_top_mm, 4);
    AppendNumber(s, lips.lip_wid_mm, 4);
    s += "," + lips.flag;
    for (const MarkerRecord& m : r.markers) {
      for (int k = 0; k < 3; ++k) AppendNumber(s, m.valid ? m.head_mm[k] : kNaN, 4);
      AppendNumber(s, m.residual_px, 4);
      s += "," + m.flag;
    }
    for (size_t i = 0; i < 30; ++i) {
      const bool has = lips.control_points_mm.size() == 30;
      for (int k = 0; k < 3; ++k) AppendNumber(s, has ? lips.control_points_mm[i][k] : kNaN, 4);
    }
    s += '\n';
  }
  return s;
}

std::vector<MarkerImages> ParseMarkerLabels(const std::string& text, const TrackingLayout& layout,
                                            const std::string& file_name) {
  std::vector<MarkerImages> images(layout.markers.size());
  std::istringstream in(text);
  std::string line;
  int labelled = 0;
  for (int n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#' || line.rfind("marker", 0) == 0) continue;
    std::istringstream ls(line);
    std::string name, view, u, v;
    const std::string where = file_name + ":" + std::to_string(n);
    if (!std::getline(ls, name, ',') || !std::getline(ls, view, ',') || !std::getline(ls, u, ',') ||
        !std::getline(ls, v, ',')) {
      throw InputError(where + ": expected marker,view,u_px,v_px");
    }
    const int i = layout.IndexOf(name);
    if (i < 0) throw InputError(where + ": marker '" + name + "' is not in the layout");
    int vi;
    if (view == "front") {
      vi = 0;
    } else if (view == "profile") {
      vi = 1;
    } else {
      throw InputError(where + ": view must be front or profile, not '" + view + "'");
    }
    double uv[2];
    const std::string* fields[2] = {&u, &v};
    for (int k = 0; k < 2; ++k) {
      size_t used = 0;
      try {
        uv[k] = std::stod(*fields[k], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || !std::isfinite(uv[k]))
        throw InputError(where + ": '" + *fields[k] + "' is not a pixel coordinate");
    }
    images[static_cast<size_t>(i)].image_px[static_cast<size_t>(vi)] =
        Eigen::Vector2d(uv[0], uv[1]);
    ++labelled;
  }
  if (labelled == 0) throw InputError(file_name + ": no marker labelled");
  return images;
}

}  // namespace artiface::tracking
