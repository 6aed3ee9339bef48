#include "pipeline/assemble.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include <nlohmann/json.hpp>

#include "pipeline/representative.h"
#include "util/error.h"

namespace artiface::pipeline {
namespace {

// The quality record's "lips_inner_depth" ("measured", "default"), or "" if none.
std::string InnerLipDepthOf(const std::string& quality_json) {
  return QualityString(quality_json, "lips_inner_depth");
}

}  // namespace

void PutResultLayout(session::SessionStore& store, const ResultLayout& layout) {
  nlohmann::json j;
  j["points"] = layout.points;
  j["measures"] = layout.measures;
  store.PutStationFile("result_layout", j.dump());
}

ResultLayout GetResultLayout(session::SessionStore& store) {
  const auto text = store.StationFile("result_layout");
  if (!text)
    throw InputError(store.db().path() +
                     ": the session has no tracked results yet (no result layout)");
  ResultLayout l;
  try {
    const auto j = nlohmann::json::parse(*text);
    l.points = j.at("points").get<std::vector<std::string>>();
    l.measures = j.at("measures").get<std::vector<std::string>>();
  } catch (const std::exception& e) {
    throw InputError(store.db().path() + ": damaged result layout: " + e.what());
  }
  return l;
}

std::vector<std::string> ProposeRepresentativeFrames(session::SessionStore& store, int window,
                                                     const JobContext& job) {
  std::map<std::int64_t, std::vector<session::Take>> by_item;
  for (const session::Take& t : store.Takes()) by_item[t.item_id].push_back(t);
  std::vector<std::string> none;
  const auto corpus = store.Corpus();
  int done = 0;
  for (const session::CorpusItem& item : corpus) {
    job.CheckCancelled();
    job.Report("propose-frames", done++, static_cast<int>(corpus.size()), item.code);
    std::optional<SteadyFrame> best;
    std::int64_t best_take = 0;
    for (const session::Take& t : by_item[item.id]) {
      std::vector<std::vector<double>> frames;
      std::vector<bool> usable;
      std::vector<int> index;
      for (int f = 0; f < t.frame_count; ++f) {
        const auto r = store.Result(t.id, f);
        if (!r) continue;
        frames.push_back(r->points);
        usable.push_back(!(r->flags & kFlagUnusable) &&
                         store.GetValidation(t.id, f) != session::Validation::kRejected);
        index.push_back(f);
      }
      const auto s = SteadiestFrame(frames, usable, window);
      if (s && (!best || s->motion_mm < best->motion_mm)) {
        best = SteadyFrame{index[static_cast<size_t>(s->frame)], s->motion_mm};
        best_take = t.id;
      }
    }
    if (best) {
      store.ProposeRepresentative(item.id, best_take, best->frame);
    } else {
      none.push_back(item.code);
    }
  }
  job.Report("propose-frames", done, static_cast<int>(corpus.size()));
  return none;
}

std::string QualityString(const std::string& quality_json, const std::string& key) {
  if (quality_json.find(key) == std::string::npos) return "";
  try {
    const auto j = nlohmann::json::parse(quality_json);
    const auto it = j.find(key);
    return it != j.end() && it->is_string() ? it->get<std::string>() : "";
  } catch (const std::exception&) {
    return "";
  }
}

AssembledTable AssembleTable(session::SessionStore& store) {
  const ResultLayout layout = GetResultLayout(store);
  AssembledTable out;
  model::Observations& obs = out.obs;
  obs.source_name = store.db().path();
  obs.dim = 3;
  obs.point_names = layout.points;
  obs.measure_names = layout.measures;
  obs.text_columns.push_back({"label", {}});
  std::vector<std::vector<double>> rows_p, rows_m;
  std::vector<bool> depth_seen;
  std::string predicted;  // items whose incisor is predicted from the skin
  int n_predicted = 0;
  for (const session::CorpusItem& item : store.Corpus()) {
    const auto rep = store.GetRepresentative(item.id);
    if (!rep) {
      out.skipped.push_back(item.code + ": no representative frame (no tracked take)");
      continue;
    }
    if (store.GetValidation(rep->take_id, rep->frame_index) == session::Validation::kRejected) {
      out.skipped.push_back(item.code + ": its representative frame is rejected");
      continue;
    }
    const auto r = store.Result(rep->take_id, rep->frame_index);
    if (!r || r->points.size() != 3 * layout.points.size() ||
        r->measures.size() != layout.measures.size()) {
      out.skipped.push_back(
          item.code + ": the result of its representative frame is missing or has another layout");
      continue;
    }
    obs.ids.push_back(item.code);
    obs.text_columns[0].second.push_back(item.code);
    rows_p.push_back(r->points);
    rows_m.push_back(r->measures);
    depth_seen.push_back(InnerLipDepthOf(r->quality_json) != "default");
    if (QualityString(r->quality_json, "incisor_source") == "predicted") {
      predicted += (n_predicted++ ? " " : "") + item.code;
    }
  }
  if (n_predicted > 0)
    out.notes.push_back("the incisor, JawHei and JawAdv of " + std::to_string(n_predicted) +
                        " item(s) (" + predicted +
                        ") predicted from the skin beads by the station's incisor predictor, "
                        "not measured by the splint");
  if (auto note = FillUnseenInnerLipDepth(store, layout, rows_p, depth_seen))
    out.notes.push_back(*note);
  FillObservationRows(layout, rows_p, rows_m, obs);
  return out;
}

std::optional<std::string> FillUnseenInnerLipDepth(session::SessionStore& store,
                                                   const ResultLayout& layout,
                                                   std::vector<std::vector<double>>& rows,
                                                   const std::vector<bool>& depth_seen) {
  ARTIFACE_CHECK(rows.size() == depth_seen.size());
  if (std::find(depth_seen.begin(), depth_seen.end(), false) == depth_seen.end())
    return std::nullopt;  // every row's depth was measured
  auto index_of = [&](const std::string& name) -> int {
    for (size_t i = 0; i < layout.points.size(); ++i)
      if (layout.points[i] == name) return static_cast<int>(i);
    return -1;
  };
  std::array<int, 30> lip{};
  for (int k = 0; k < 30; ++k) {
    char name[8];
    std::snprintf(name, sizeof name, "lip%02d", k + 1);
    lip[static_cast<size_t>(k)] = index_of(name);
    if (lip[static_cast<size_t>(k)] < 0) return std::nullopt;  // no lips in this layout
  }
  auto x_of = [&](const std::vector<double>& pts, int k) {
    return pts[3 * static_cast<size_t>(lip[static_cast<size_t>(k - 1)])];
  };
  // The speaker's frames with the inner depth measured: (x05, x05 - x20), (x13, x13 - x27).
  std::array<std::vector<double>, 2> outer, offset;
  for (const session::Take& t : store.Takes()) {
    for (const session::FrameResult& r : store.Results(t.id)) {
      if ((r.flags & kFlagUnusable) || InnerLipDepthOf(r.quality_json) != "measured") continue;
      if (r.points.size() != 3 * layout.points.size()) continue;
      const double x05 = x_of(r.points, 5), x20 = x_of(r.points, 20), x13 = x_of(r.points, 13),
                   x27 = x_of(r.points, 27);
      if (!std::isfinite(x05 + x20 + x13 + x27)) continue;
      outer[0].push_back(x05);
      offset[0].push_back(x05 - x20);
      outer[1].push_back(x13);
      offset[1].push_back(x13 - x27);
    }
  }
  const size_t n = outer[0].size();
  if (n < 3) return std::nullopt;
  // Per lip: offset = a + b (x - mean).
  std::array<double, 2> a{}, b{}, mean{};
  for (size_t u = 0; u < 2; ++u) {
    double mx = 0, my = 0;
    for (size_t i = 0; i < n; ++i) {
      mx += outer[u][i];
      my += offset[u][i];
    }
    mx /= static_cast<double>(n);
    my /= static_cast<double>(n);
    double sxx = 0, sxy = 0;
    for (size_t i = 0; i < n; ++i) {
      sxx += (outer[u][i] - mx) * (outer[u][i] - mx);
      sxy += (outer[u][i] - mx) * (offset[u][i] - my);
    }
    const double spread = std::sqrt(sxx / static_cast<double>(n));
    mean[u] = mx;
    a[u] = my;
    b[u] = n >= 6 && spread >= 0.5 ? sxy / sxx : 0.0;
  }
  int filled = 0;
  for (size_t row = 0; row < rows.size(); ++row) {
    if (depth_seen[row]) continue;
    std::vector<double>& pts = rows[row];
    if (pts.size() != 3 * layout.points.size()) continue;
    const double xc = 0.5 * (x_of(pts, 1) + x_of(pts, 9));  // the commissures
    // Upper: lip17..23 (midline lip20) behind lip05; lower: lip24..30 (lip27) behind lip13.
    const int mid[2] = {20, 27}, out_mid[2] = {5, 13}, first[2] = {17, 24};
    bool changed = false;
    for (size_t u = 0; u < 2; ++u) {
      const double x_out = x_of(pts, out_mid[u]), x_old = x_of(pts, mid[u]);
      const double x_new = x_out - (a[u] + b[u] * (x_out - mean[u]));
      if (!std::isfinite(x_new) || !std::isfinite(xc) || std::abs(x_old - xc) < 1e-6) continue;
      const double scale = (x_new - xc) / (x_old - xc);
      for (int k = first[u]; k < first[u] + 7; ++k) {
        double& x = pts[3 * static_cast<size_t>(lip[static_cast<size_t>(k - 1)])];
        x = xc + (x - xc) * scale;
      }
      changed = true;
    }
    filled += changed;
  }
  if (filled == 0) return std::nullopt;
  char text[320];
  std::snprintf(text, sizeof text,
                "inner lip depth of %d item(s) whose opening is not seen, from the speaker's %zu "
                "frames where it is: x(lip05) - x(lip20) = %.2f %+.3f (x(lip05) - %.2f) mm, "
                "x(lip13) - x(lip27) = %.2f %+.3f (x(lip13) - %.2f) mm",
                filled, n, a[0], b[0], mean[0], a[1], b[1], mean[1]);
  return std::string(text);
}

void FillObservationRows(const ResultLayout& layout,
                         const std::vector<std::vector<double>>& point_rows,
                         const std::vector<std::vector<double>>& measure_rows,
                         model::Observations& obs) {
  const auto n = static_cast<Eigen::Index>(point_rows.size());
  obs.coords.resize(n, static_cast<Eigen::Index>(3 * layout.points.size()));
  obs.measures.resize(n, static_cast<Eigen::Index>(layout.measures.size()));
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index c = 0; c < obs.coords.cols(); ++c)
      obs.coords(i, c) = point_rows[static_cast<size_t>(i)][static_cast<size_t>(c)];
    for (Eigen::Index c = 0; c < obs.measures.cols(); ++c)
      obs.measures(i, c) = measure_rows[static_cast<size_t>(i)][static_cast<size_t>(c)];
  }
}

}  // namespace artiface::pipeline
