#include "pipeline/synthetic_session.h"

#include <array>
#include <cmath>
#include <map>

#include <nlohmann/json.hpp>

#include "capture/recording.h"
#include "formats/csv.h"
#include "pipeline/assemble.h"
#include "synth/articulation.h"
#include "synth/calibration/calibration_scene.h"
#include "synth/ground_truth.h"
#include "synth/scene.h"
#include "synth/session_writer.h"
#include "util/atomic_file.h"
#include "util/error.h"
#include "util/file_hash.h"

namespace artiface::pipeline {
namespace {

namespace fs = std::filesystem;

}  // namespace

SyntheticStudy WriteSyntheticStudy(const SyntheticStudyOptions& o) {
  SyntheticStudy st;
  st.items = o.items;
  if (st.items.empty())
    for (const synth::CorpusItem& it : synth::ReferenceCorpus()) st.items.push_back(it.id);
  st.db = o.dir / "session.db";
  if (fs::exists(st.db))
    throw InputError(st.db.string() + ": exists already; a new study needs a new folder");
  std::error_code ec;
  fs::create_directories(o.dir, ec);
  if (ec) throw InputError(o.dir.string() + ": cannot create the folder (" + ec.message() + ")");
  const int total = 1 + static_cast<int>(st.items.size());
  auto progress = [&](const std::string& what, int done) {
    if (o.progress) o.progress(what, done, total);
  };

  // The calibration sequence, on the rig that films the face, with the box where the face is.
  const calib::MirrorRig rig = synth::DefaultRig();
  synth::CalibrationSceneOptions co;
  co.num_frames = o.calibration_frames;
  co.seed = o.seed;
  co.centre_mm = synth::DefaultWorldFromHead().translation;
  progress("calibration sequence", 0);
  const synth::CalibrationScene cs = synth::MakeCalibrationScene(co, rig);
  synth::WriteCalibrationSequence(o.dir / "calibration", cs, co);

  // One take per item.
  for (size_t i = 0; i < st.items.size(); ++i) {
    progress("take " + st.items[i], static_cast<int>(i) + 1);
    synth::SessionSpec spec;
    spec.out_dir = o.dir / "takes" / st.items[i];
    spec.items = {st.items[i]};
    spec.frames_per_item = o.frames_per_item;
    spec.seed = o.seed * 1000 + i;
    for (const SyntheticStudyOptions::LostMarker& l : o.lost_markers) {
      if (l.item != st.items[i]) continue;
      synth::Occlusion occ;
      occ.marker = l.marker;
      occ.first_frame = occ.last_frame = l.from_frame;
      occ.lost = true;
      spec.scene.occlusions.push_back(occ);
    }
    synth::WriteSyntheticSession(spec);
    st.take_dirs.push_back(spec.out_dir);
  }

  session::SessionStore s(st.db.string());
  s.SetSpeaker("synthetic", "artiface demo, seed " + std::to_string(o.seed));
  for (const std::string& id : st.items) s.AddCorpusItem(id, synth::FindCorpusItem(id).ipa);
  s.PutStationFile("rig", ReadFile(st.take_dirs[0] / "rig.json"));
  s.PutStationFile("bead_layout", ReadFile(st.take_dirs[0] / "beads.json"));
  nlohmann::json seq;
  const fs::path cal = fs::absolute(o.dir / "calibration");
  seq["rig"] = (cal / "rig.json").string();
  seq["object"] = (cal / "object.txt").string();
  seq["images"] = cal.string();
  s.PutStationFile("calibration_sequence", seq.dump(2));
  for (size_t i = 0; i < st.items.size(); ++i) {
    const fs::path video = fs::absolute(st.take_dirs[i] / "session.afv");
    capture::RecordingReader reader(video);
    reader.Open();
    std::vector<session::FrameInfo> frames;
    for (int64_t f = 0; f < reader.FrameCount(); ++f)
      frames.push_back({static_cast<int>(f), reader.SequenceAt(f), reader.TimestampAt(f), 0});
    session::Take take;
    take.item_id = s.FindItem(st.items[i])->id;
    take.video_path = video.string();
    take.content_hash = FileContentHash(video);
    take.frame_count = static_cast<int>(frames.size());
    const auto id = s.AddTake(take, frames);
    // The simulated clicks: each reference (or every marker) visible in a view of frame 0, to
    // the nearest pixel.
    std::vector<session::MarkerLabel> clicks;
    for (const synth::TruthPointRow& r :
         synth::ReadTruthPoints(st.take_dirs[i] / "truth_points.csv")) {
      if (r.frame != 0) break;
      const bool reference = r.name.rfind("ref", 0) == 0;
      const bool marker = reference || (o.click_every_marker && (r.name.rfind("skin", 0) == 0 ||
                                                                 r.name.rfind("splint", 0) == 0));
      if (!marker || r.lost) continue;
      for (int v = 0; v < 2; ++v)
        if (r.visible[static_cast<size_t>(v)])
          clicks.push_back({r.name, v, std::round(r.image_px[static_cast<size_t>(v)].x()),
                            std::round(r.image_px[static_cast<size_t>(v)].y())});
    }
    s.SetTakeLabels(id, clicks);
  }
  progress("done", total);
  return st;
}

model::Observations TruthAtRepresentativeFrames(session::SessionStore& s, const SyntheticStudy& st,
                                                bool middle_if_none) {
  const ResultLayout layout = GetResultLayout(s);
  model::Observations obs;
  obs.source_name = "the generator's truth";
  obs.dim = 3;
  obs.point_names = layout.points;
  obs.measure_names = layout.measures;
  obs.text_columns.push_back({"label", {}});
  std::vector<std::vector<double>> rows_p, rows_m;
  for (size_t i = 0; i < st.items.size(); ++i) {
    const auto item = s.FindItem(st.items[i]);
    if (!item) continue;
    // The pipeline's representative frame; where it chose none, the middle of the take.
    const auto rep = s.GetRepresentative(item->id);
    int frame = -1;
    if (rep) {
      const auto take = s.GetTake(rep->take_id);
      if (take && take->item_id == item->id) frame = rep->frame_index;
    } else if (!middle_if_none) {
      continue;
    } else {
      for (const session::Take& t : s.Takes())
        if (t.item_id == item->id && frame < 0) frame = t.frame_count / 2;
    }
    if (frame < 0) continue;
    const fs::path dir = st.take_dirs[i];
    std::map<std::string, Eigen::Vector3d> truth;
    for (const synth::TruthPointRow& p : synth::ReadTruthPoints(dir / "truth_points.csv"))
      if (p.frame == frame) truth[p.name] = p.head_mm;
    std::vector<double> pts(3 * layout.points.size(), NAN), ms(layout.measures.size(), NAN);
    for (size_t p = 0; p < layout.points.size(); ++p)
      if (truth.count(layout.points[p]))
        for (int a = 0; a < 3; ++a)
          pts[3 * p + static_cast<size_t>(a)] = truth[layout.points[p]][a];
    const auto path = dir / "truth_frames.csv";
    const auto recs = formats::ParseCsv(ReadFile(path), path.string());
    if (recs.empty()) throw InputError(path.string() + ": empty");
    std::map<std::string, size_t> col;
    for (size_t c = 0; c < recs[0].fields.size(); ++c) col[recs[0].fields[c]] = c;
    for (size_t k = 1; k < recs.size(); ++k) {
      if (std::stoi(recs[k].fields.at(col.at("frame"))) != frame) continue;
      for (size_t m = 0; m < layout.measures.size(); ++m)
        if (col.count(layout.measures[m]))
          ms[m] = std::stod(recs[k].fields.at(col.at(layout.measures[m])));
    }
    obs.ids.push_back(st.items[i]);
    obs.text_columns[0].second.push_back(st.items[i]);
    rows_p.push_back(pts);
    rows_m.push_back(ms);
  }
  FillObservationRows(layout, rows_p, rows_m, obs);
  return obs;
}

TruthComparison CompareWithTruth(session::SessionStore& s, const SyntheticStudy& st) {
  const model::Observations truth = TruthAtRepresentativeFrames(s, st);
  const AssembledTable got = AssembleTable(s);
  struct Acc {
    int compared = 0, missing = 0;
    double sum2 = 0, max = 0;
  };
  std::map<std::string, Acc> acc;
  std::array<Acc, 2> lip_acc;  // seen; inner points of closed lips
  TruthComparison out;
  for (int i = 0; i < got.obs.num_observations(); ++i) {
    int ti = -1;
    for (int k = 0; k < truth.num_observations(); ++k)
      if (truth.ids[static_cast<size_t>(k)] == got.obs.ids[static_cast<size_t>(i)]) ti = k;
    if (ti < 0) continue;
    ++out.items;
    bool closed = false;  // the lips, in truth
    for (int m = 0; m < static_cast<int>(truth.measure_names.size()); ++m)
      if (truth.measure_names[static_cast<size_t>(m)] == "LipHei")
        closed = truth.measures(ti, m) <= 0;
    for (int p = 0; p < got.obs.num_points(); ++p) {
      const std::string& name = got.obs.point_names[static_cast<size_t>(p)];
      const std::string group = name.rfind("lip", 0) == 0    ? "lips"
                                : name.rfind("skin", 0) == 0 ? "skin"
                                                             : name;
      const Eigen::Vector3d g = got.obs.coords.block(i, 3 * p, 1, 3).transpose();
      const Eigen::Vector3d t = truth.coords.block(ti, 3 * p, 1, 3).transpose();
      if (!t.allFinite()) continue;
      Acc& a = acc[group];
      if (!g.allFinite()) {
        ++a.missing;
        continue;
      }
      const double e = (g - t).norm();
      if (group == "lips") {
        const bool inner = name >= "lip17";
        Acc& b = lip_acc[inner && closed ? 1 : 0];
        ++b.compared;
        b.sum2 += e * e;
        b.max = std::max(b.max, e);
      }
      ++a.compared;
      a.sum2 += e * e;
      a.max = std::max(a.max, e);
    }
    for (int m = 0; m < static_cast<int>(got.obs.measure_names.size()); ++m) {
      const double g = got.obs.measures(i, m), t = truth.measures(ti, m);
      if (!std::isfinite(t)) continue;
      Acc& a = acc[got.obs.measure_names[static_cast<size_t>(m)]];
      if (!std::isfinite(g)) {
        ++a.missing;
        continue;
      }
      ++a.compared;
      a.sum2 += (g - t) * (g - t);
      a.max = std::max(a.max, std::abs(g - t));
    }
  }
  for (const char* name :
       {"incisor", "skin", "lips", "JawHei", "JawAdv", "ProTop", "LipHei", "LipTop"}) {
    if (!acc.count(name)) continue;
    const Acc& a = acc[name];
    out.rows.push_back(
        {name, a.compared, a.missing, a.compared ? std::sqrt(a.sum2 / a.compared) : NAN, a.max});
  }
  const char* lip_names[2] = {"lips seen", "lips inner, closed"};
  for (int k = 0; k < 2; ++k) {
    const Acc& a = lip_acc[static_cast<size_t>(k)];
    if (a.compared == 0) continue;
    out.lip_breakdown.push_back(
        {lip_names[k], a.compared, 0, std::sqrt(a.sum2 / a.compared), a.max});
  }
  return out;
}

double ComparisonTolerance(const std::string& name) {
  if (name == "skin") return 0.3;
  if (name == "incisor" || name == "lips") return 0.5;
  return 0.3;  // measures
}

IdentityCheck CheckIdentities(session::SessionStore& s, const SyntheticStudy& st, double wrong_mm) {
  const ResultLayout layout = GetResultLayout(s);
  IdentityCheck out;
  const std::vector<session::Take> takes = s.Takes();
  for (size_t i = 0; i < st.items.size(); ++i) {
    const auto item = s.FindItem(st.items[i]);
    if (!item) continue;
    std::map<std::pair<int64_t, std::string>, Eigen::Vector3d> truth;
    bool read = false;
    for (const session::Take& t : takes) {
      if (t.item_id != item->id) continue;
      if (!read) {
        for (const synth::TruthPointRow& p :
             synth::ReadTruthPoints(st.take_dirs[i] / "truth_points.csv"))
          truth[{p.frame, p.name}] = p.head_mm;
        read = true;
      }
      ++out.takes;
      for (const session::FrameResult& r : s.Results(t.id)) {
        ++out.frames;
        for (size_t p = 0; p < layout.points.size(); ++p) {
          const std::string& name = layout.points[p];
          if (name.rfind("skin", 0) != 0 && name.rfind("ref", 0) != 0) continue;
          if (3 * p + 2 >= r.points.size()) continue;
          const Eigen::Vector3d g(r.points[3 * p], r.points[3 * p + 1], r.points[3 * p + 2]);
          const auto it = truth.find({r.frame_index, name});
          if (!g.allFinite() || it == truth.end()) continue;
          const double e = (g - it->second).norm();
          ++out.points;
          if (e > wrong_mm) ++out.wrong;
          if (e > out.worst_mm) {
            out.worst_mm = e;
            out.worst_where = st.items[i] + " frame " + std::to_string(r.frame_index) + " " + name;
          }
        }
      }
    }
  }
  return out;
}

}  // namespace artiface::pipeline
