// The incisor without the splint: a group predictor (skin -> incisor, model/group_predictor.h)
// fitted on one synthetic splint session's table, applied to the tracked frames of another
// session (other per-take offsets, tremor, noise and head motion) where the splint is
// present, so that the prediction is compared with both the truth and the splint's measure.
// The paper kept the prediction error under 1 mm. And the binding's refusals.
#include "tracking/incisor_prediction.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calib/view_camera.h"
#include "formats/model_io.h"
#include "model/group_predictor.h"
#include "model/observations.h"
#include "synth/articulation.h"
#include "synth/scene.h"
#include "tests/tracking/scene_fixture.h"
#include "tracking/layout.h"
#include "tracking/track_take.h"
#include "util/error.h"

namespace artiface::tracking {
namespace {

using ::testing::HasSubstr;

// The session table's point layout (pipeline's TrackedResultLayout): incisor, lip01..lip30,
// skin01..skin32, head frame, mm.
std::vector<std::string> TablePoints() {
  std::vector<std::string> names{"incisor"};
  for (int i = 0; i < 30; ++i) names.push_back(synth::LipName(i));
  for (int i = 0; i < 32; ++i) names.push_back(synth::SkinName(i));
  return names;
}

// The generator's true articulation table of a splint session: one row per corpus item, at
// the middle of its take (the plateau), as the pipeline's table holds them.
model::Observations TrueTable(const synth::BeadLayout& layout, int frames_per_item,
                              uint64_t seed) {
  std::vector<std::string> items;
  for (const synth::CorpusItem& it : synth::ReferenceCorpus()) items.push_back(it.id);
  const auto session = synth::GenerateSession(items, frames_per_item, seed);
  model::Observations obs;
  obs.source_name = "true table (seed " + std::to_string(seed) + ")";
  obs.point_names = TablePoints();
  obs.dim = 3;
  std::vector<synth::Articulation> rows;
  for (const synth::FrameArticulation& f : session) {
    if (f.frame_in_item != frames_per_item / 2) continue;
    rows.push_back(synth::Articulate(f.params, layout));
    obs.ids.push_back(f.item);
  }
  obs.coords.resize(static_cast<Eigen::Index>(rows.size()), 3 * obs.num_points());
  for (size_t r = 0; r < rows.size(); ++r) {
    const auto i = static_cast<Eigen::Index>(r);
    obs.coords.row(i).segment<3>(0) = rows[r].incisor.transpose();
    for (int k = 0; k < 30; ++k) obs.coords.row(i).segment<3>(3 + 3 * k) = rows[r].lips[static_cast<size_t>(k)].transpose();
    for (int k = 0; k < 32; ++k)
      obs.coords.row(i).segment<3>(93 + 3 * k) = rows[r].skin[static_cast<size_t>(k)].transpose();
  }
  obs.measures.resize(obs.coords.rows(), 0);
  return obs;
}

// A session rendered and tracked as the pipeline does (each view's lamp estimated, no lips),
// from clicks on its first frame, with the true incisor of every frame.
struct TrackedSession {
  std::vector<FrameRecord> records;
  std::vector<Eigen::Vector3d> truth;  // incisor, head frame
};

TrackedSession Track(const TrackingLayout& layout, const synth::BeadLayout& synth_layout,
                     const std::vector<std::string>& items, int frames_per_item, uint64_t seed) {
  synth::SceneOptions scene_options;
  scene_options.seed = seed;
  const synth::SceneRenderer scene(synth::DefaultRig(), synth_layout, scene_options);
  const auto session = synth::GenerateSession(items, frames_per_item, seed);
  TrackTakeOptions options;
  options.tracker.estimate_light = true;
  options.lips.reset();
  options.initial_images =
      testing::ClicksFromTruth(layout, scene.Truth(0, session[0]), /*round_to_pixel=*/true);
  TrackedSession out;
  size_t next = 0;
  const FrameReader reader = [&](int64_t& frame, cv::Mat& bgr) {
    if (next >= session.size()) return false;
    frame = static_cast<int64_t>(next);
    const synth::FrameTruth t = scene.Render(frame, session[next++], bgr);
    EXPECT_EQ(t.points.front().name, "incisor");
    out.truth.push_back(t.points.front().head_mm);
    return true;
  };
  out.records = TrackTake(reader, calib::ViewCamerasOf(scene.rig()),
                          {testing::RegionRect(scene.rig(), calib::View::kFront),
                           testing::RegionRect(scene.rig(), calib::View::kProfile)},
                          layout, options);
  EXPECT_EQ(out.records.size(), session.size());
  return out;
}

// The table the station would hold from a tracked splint session: one row per frame with the
// splint's incisor, the skin beads as tracked (missing where not measured).
model::Observations TrackedTable(const TrackingLayout& layout, const TrackedSession& s) {
  model::Observations obs;
  obs.source_name = "tracked splint session";
  obs.point_names = TablePoints();
  obs.dim = 3;
  std::vector<const FrameRecord*> rows;
  for (const FrameRecord& r : s.records)
    if (r.incisor_source == IncisorSource::kSplint) rows.push_back(&r);
  obs.coords = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(rows.size()),
                                         3 * obs.num_points(), kNaN);
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    obs.ids.push_back("frame" + std::to_string(rows[i]->frame));
    obs.coords.row(row).segment<3>(0) = rows[i]->incisor_head_mm.transpose();
    for (int p = 0; p < obs.num_points(); ++p) {
      const int m = layout.IndexOf(obs.point_names[static_cast<size_t>(p)]);
      if (m < 0 || !rows[i]->markers[static_cast<size_t>(m)].valid) continue;
      obs.coords.row(row).segment<3>(3 * p) =
          rows[i]->markers[static_cast<size_t>(m)].head_mm.transpose();
    }
  }
  obs.measures.resize(obs.coords.rows(), 0);
  return obs;
}

struct Errors {
  double ss = 0, max = 0;
  int n = 0;
  void Add(const Eigen::Vector3d& e) {
    ss += e.squaredNorm();
    max = std::max(max, e.norm());
    ++n;
  }
  double Rms() const { return n ? std::sqrt(ss / n) : 0; }
};

TEST(IncisorPrediction, FromTheSkinWithinAMillimetreOfTheTruthOnTrackedFrames) {
  const synth::BeadLayout synth_layout = synth::DefaultBeadLayout();
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth_layout), "default");

  // The session to predict: a spread of items over the jaw's range, tracked with the splint
  // so that its measure is known too. The whole takes: onsets and offsets, not only the
  // plateaus a table holds.
  const TrackedSession test = Track(
      layout, synth_layout, {"a", "i", "u", "E", "O", "y", "apa", "iki", "uSu", "ala"}, 12, 5);
  const std::vector<FrameRecord>& records = test.records;
  const std::vector<Eigen::Vector3d>& truth = test.truth;
  ASSERT_FALSE(records.empty());

  // The predictor's inputs: the skin beads this tracking measures (in 90 % of the frames with
  // a head frame). Beads on the face's outline are not measured in the profile view
  // (docs/tracking.md), and a predictor needing one would predict in no frame. Which beads
  // are measured is a property of the station, not of the values compared below.
  int head_frames = 0;
  std::vector<int> measured(layout.markers.size(), 0);
  for (const FrameRecord& r : records) {
    if (!r.quality.head_valid) continue;
    ++head_frames;
    for (size_t m = 0; m < r.markers.size(); ++m) measured[m] += r.markers[m].valid;
  }
  ASSERT_GT(head_frames, static_cast<int>(records.size()) * 9 / 10);
  const std::vector<std::string> points = TablePoints();
  std::vector<int> inputs;
  std::string input_names;
  for (size_t p = 0; p < points.size(); ++p) {
    const int m = layout.IndexOf(points[p]);
    if (m < 0 || layout.markers[static_cast<size_t>(m)].kind != MarkerKind::kSkin) continue;
    if (measured[static_cast<size_t>(m)] * 10 < head_frames * 9) continue;
    inputs.push_back(static_cast<int>(p));
    input_names += " " + points[p];
  }
  std::printf("predictor inputs (%zu skin beads):%s\n", inputs.size(), input_names.c_str());
  ASSERT_GE(inputs.size(), 12u);

  // Two splint sessions to fit on, other items and seeds than the session predicted: (a) the
  // generator's true table (34 items at their plateau), (b) the table of a tracked session,
  // every frame with the splint's incisor. Each written and read back as the file `artiface
  // track --incisor-predictor` reads.
  struct Fit {
    const char* name;
    IncisorPredictor predictor;
  };
  std::vector<Fit> fits;
  const TrackedSession training =
      Track(layout, synth_layout, {"e", "o", "2", "9", "ata", "aka", "ifi", "usu", "iSi", "ulu"},
            12, 3);
  const model::Observations tables[2] = {TrueTable(synth_layout, 16, 1),
                                         TrackedTable(layout, training)};
  ASSERT_EQ(tables[0].num_observations(), 34);
  for (int t = 0; t < 2; ++t) {
    const model::GroupPredictor fitted =
        model::FitGroupPredictor(tables[t], inputs, {0}, "skin", "incisor");
    const formats::GroupPredictorFile file = formats::ParseGroupPredictorFile(
        formats::FormatGroupPredictor(fitted, tables[t].point_names), "P.json");
    fits.push_back({t == 0 ? "true table" : "tracked table",
                    BindIncisorPredictor(file.predictor, file.point_names, layout, "P.json")});
    std::printf(
        "predictor on the %s (%d rows, %d dropped for a missing bead): lambda %.3g, "
        "leave-one-out RMS %.2g mm per coordinate, nested %.2g, predicting the mean %.3f\n",
        fits.back().name, fitted.observations, fitted.dropped, fitted.lambda, fitted.loo_rms,
        fitted.nested_loo_rms, fitted.baseline_rms);
    EXPECT_GE(fitted.observations, 30);
  }

  for (const Fit& fit : fits) {
    const IncisorPredictor& predictor = fit.predictor;
    Errors vs_truth, vs_splint, splint_vs_truth, on_splint_frames;
    int predicted = 0;
    for (size_t f = 0; f < records.size(); ++f) {
      const FrameRecord& r = records[f];
      const std::optional<Eigen::Vector3d> p = PredictIncisor(predictor, r);
      if (!p) continue;
      ++predicted;
      vs_truth.Add(*p - truth[f]);
      if (r.incisor_source == IncisorSource::kSplint) {
        on_splint_frames.Add(*p - truth[f]);
        vs_splint.Add(*p - r.incisor_head_mm);
        splint_vs_truth.Add(r.incisor_head_mm - truth[f]);
      }
    }
    std::printf(
        "fitted on the %s: %zu frames, %d with a head frame, %d with every input measured "
        "(predicted), %d of them with the splint's incisor\n",
        fit.name, records.size(), head_frames, predicted, vs_splint.n);
    std::printf("  predicted vs truth: RMS %.3f mm, max %.3f mm (%d frames)\n", vs_truth.Rms(),
                vs_truth.max, vs_truth.n);
    std::printf("  predicted vs truth on the splint frames: RMS %.3f mm, max %.3f mm\n",
                on_splint_frames.Rms(), on_splint_frames.max);
    std::printf("  predicted vs splint-measured: RMS %.3f mm, max %.3f mm\n", vs_splint.Rms(),
                vs_splint.max);
    std::printf("  splint-measured vs truth: RMS %.3f mm, max %.3f mm\n",
                splint_vs_truth.Rms(), splint_vs_truth.max);
    EXPECT_GE(predicted * 10, head_frames * 8) << fit.name;
    EXPECT_GE(vs_splint.n, predicted / 2) << fit.name;
    // The paper's bound, and a gross bound on any one frame.
    EXPECT_LT(vs_truth.Rms(), 1.0) << fit.name;
    EXPECT_LT(vs_truth.max, 3.0) << fit.name;
    EXPECT_LT(vs_splint.Rms(), 1.0) << fit.name;
  }

  const IncisorPredictor& predictor = fits.front().predictor;
  // As tracked, frames with the splint's incisor are left as they are, the others filled where
  // every input is measured. Without the splint: the same frames with the jaw pose taken away
  // are filled from the skin, and say so.
  int filled = 0;
  for (const FrameRecord& r : records) {
    const bool can = PredictIncisor(predictor, r).has_value();
    const bool splint = r.incisor_source == IncisorSource::kSplint;
    EXPECT_EQ(splint, r.quality.jaw_valid) << "frame " << r.frame;
    FrameRecord with = r;
    EXPECT_EQ(FillPredictedIncisor(predictor, with), can && !splint) << "frame " << r.frame;
    if (splint) {
      EXPECT_EQ(with.incisor_source, IncisorSource::kSplint);
      EXPECT_EQ(with.incisor_head_mm, r.incisor_head_mm);
    }
    FrameRecord without = r;
    without.quality.jaw_valid = false;
    without.incisor_source = IncisorSource::kNone;
    without.incisor_head_mm = Eigen::Vector3d::Constant(kNaN);
    without.jaw_hei_mm = without.jaw_adv_mm = kNaN;
    EXPECT_EQ(FillPredictedIncisor(predictor, without), can) << "frame " << r.frame;
    if (!can) {
      EXPECT_EQ(without.incisor_source, IncisorSource::kNone);
      EXPECT_TRUE(std::isnan(without.jaw_hei_mm));
      continue;
    }
    ++filled;
    EXPECT_EQ(without.incisor_source, IncisorSource::kPredicted);
    EXPECT_EQ(without.incisor_head_mm, *PredictIncisor(predictor, r));
    EXPECT_EQ(without.jaw_hei_mm, without.incisor_head_mm.z());
    EXPECT_EQ(without.jaw_adv_mm, without.incisor_head_mm.x());
    EXPECT_FALSE(without.quality.jaw_valid);  // still no jaw pose: the splint was not seen
    const std::string csv = FrameRecordsToCsv(layout, {without});
    EXPECT_THAT(csv, HasSubstr(",incisor_source,"));
    EXPECT_THAT(csv, HasSubstr(",predicted,"));
  }
  EXPECT_GE(filled * 10, head_frames * 8);
}

TEST(IncisorPrediction, RefusesAPredictorThatDoesNotFitTheLayout) {
  const TrackingLayout layout =
      TrackingLayoutFromJson(synth::BeadLayoutToJson(synth::DefaultBeadLayout()), "default");
  const std::vector<std::string> points = TablePoints();  // lip01 is point 1, skin01 point 31
  model::GroupPredictor gp;
  gp.from_group = "skin";
  gp.to_group = "incisor";
  gp.dim = 3;
  auto set_inputs = [&](const std::vector<int>& pts) {
    gp.input_coords.clear();
    for (int p : pts)
      for (int a = 0; a < 3; ++a) gp.input_coords.push_back(3 * p + a);
    gp.input_mean = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(gp.input_coords.size()));
    gp.weights = Eigen::MatrixXd::Zero(3, static_cast<Eigen::Index>(gp.input_coords.size()));
  };
  gp.output_coords = {0, 1, 2};
  gp.output_mean = Eigen::Vector3d(1, 2, 3);
  set_inputs({31, 40});
  EXPECT_NO_THROW(BindIncisorPredictor(gp, points, layout, "P.json"));

  auto message = [&](const model::GroupPredictor& g, const std::vector<std::string>& names) {
    try {
      BindIncisorPredictor(g, names, layout, "P.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // An input point that is not a marker (a lip point), or a splint marker.
  set_inputs({31, 1});
  EXPECT_THAT(message(gp, points), HasSubstr("P.json"));
  EXPECT_THAT(message(gp, points), HasSubstr("'lip01' is not a marker of the bead layout"));
  std::vector<std::string> with_splint = points;
  with_splint.push_back("splint1");
  set_inputs({31, static_cast<int>(with_splint.size()) - 1});
  EXPECT_THAT(message(gp, with_splint), HasSubstr("'splint1' is a splint marker"));
  // Not 3-D.
  set_inputs({31, 40});
  model::GroupPredictor flat = gp;
  flat.dim = 2;
  EXPECT_THAT(message(flat, points), HasSubstr("P.json"));
  EXPECT_THAT(message(flat, points), HasSubstr("2-D"));
  // The output is not the incisor.
  model::GroupPredictor lips = gp;
  lips.output_coords = {3, 4, 5};
  EXPECT_THAT(message(lips, points), HasSubstr("lip01 (x)"));
  // A file without its point names, or coordinates beyond them.
  EXPECT_THAT(message(gp, {}), HasSubstr("is not one of the 0 points"));
  // Sizes that disagree (a hand-edited file).
  model::GroupPredictor bad = gp;
  bad.weights = Eigen::MatrixXd::Zero(3, 2);
  EXPECT_THAT(message(bad, points), HasSubstr("do not agree"));
}

}  // namespace
}  // namespace artiface::tracking
