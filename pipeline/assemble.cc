#include "pipeline/assemble.h"

#include <limits>
#include <map>

#include <nlohmann/json.hpp>

#include "pipeline/representative.h"
#include "util/error.h"

namespace artiface::pipeline {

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
  }
  FillObservationRows(layout, rows_p, rows_m, obs);
  return out;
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
