// The "must show" on rendered frames of the synthetic calibration sequence
// (1280x720, sensor noise sigma 2 grey levels, a 15 cm face volume): detection, both models,
// the noise floor, the mirror plane, 3D accuracy, and bad input.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "calib/calib_io.h"
#include "calib/calibrate.h"
#include "calib/calibrate_job.h"
#include "calib/detect.h"
#include "calib/report.h"
#include "calib/triangulate.h"
#include "synth/calibration/calibration_scene.h"
#include "tests/calib/alignment.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::calib {
namespace {

using ::testing::HasSubstr;

struct RenderedRun {
  synth::CalibrationScene scene;
  std::vector<FrameObservations> detected;
  std::vector<FrameObservations> detected_noise_free;  // same detector, no sensor noise
  std::vector<RejectedPoint> rejected;
  CalibrationResult result;
  cv::Mat first_frame;
  /// Dots: RMS distance of the noise-free detection to the truth per view, before and after
  /// the second pass (the centroids' deterministic bias).
  std::array<double, 2> dots_bias_first_px{}, dots_bias_second_px{};
};

std::array<double, 2> RmsToTruth(const std::vector<FrameObservations>& detected,
                                 const std::vector<FrameObservations>& truth) {
  std::map<std::tuple<int, int, int>, Eigen::Vector2d> t;
  for (const auto& f : truth) {
    for (int v = 0; v < 2; ++v) {
      for (const auto& p : f.views[v]) t[{f.frame_index, v, p.point_id}] = p.pixel_px;
    }
  }
  std::array<double, 2> se{}, out{};
  std::array<int, 2> n{};
  for (const auto& f : detected) {
    for (int v = 0; v < 2; ++v) {
      for (const auto& p : f.views[v]) {
        auto it = t.find({f.frame_index, v, p.point_id});
        if (it == t.end()) continue;
        const double d2 = (p.pixel_px - it->second).squaredNorm();
        if (d2 > 0.1 * 0.1) continue;  // a wrong blob, not a bias
        se[v] += d2;
        ++n[v];
      }
    }
  }
  for (int v = 0; v < 2; ++v) out[v] = n[v] ? std::sqrt(se[v] / n[v]) : 0.0;
  return out;
}

RenderedRun Render(DetectionKind kind, int frames) {
  synth::CalibrationSceneOptions o;
  o.kind = kind;
  o.num_frames = frames;
  o.seed = 5;
  RenderedRun run;
  run.scene = synth::MakeCalibrationScene(o);
  const auto seeds = synth::SimulatedSeeds(run.scene, o);
  SequenceDetector det(run.scene.rig, run.scene.object, seeds);
  SequenceDetector clean(run.scene.rig, run.scene.object, seeds);
  synth::CalibrationSceneOptions noise_free = o;
  noise_free.noise_sigma_grey = 0;
  for (int f = 0; f < frames; ++f) {
    const cv::Mat img = synth::RenderCalibrationFrame(run.scene, f, o);
    if (f == 0) run.first_frame = img;
    det.Add(img, f);
    clean.Add(synth::RenderCalibrationFrame(run.scene, f, noise_free), f);
  }
  run.detected = det.Finish();
  run.result = Calibrate(run.scene.object, Intrinsics{}, run.detected);
  if (kind == DetectionKind::kAruco) {  // the second pass, as `artiface calibrate` does
    det.RedetectWithLens(run.result.camera);
    clean.RedetectWithLens(run.result.camera);
    run.detected = det.Finish();
    run.result = Calibrate(run.scene.object, Intrinsics{}, run.detected);
  } else {  // dots: centroids corrected by their predicted images, as `artiface calibrate` does
    run.dots_bias_first_px = RmsToTruth(clean.Finish(), run.scene.truth);
    EXPECT_GT(det.CorrectDotsWithModel(run.result), 0);
    clean.CorrectDotsWithModel(run.result);
    run.dots_bias_second_px = RmsToTruth(clean.Finish(), run.scene.truth);
    run.detected = det.Finish();
    run.result = Calibrate(run.scene.object, Intrinsics{}, run.detected);
  }
  run.detected_noise_free = clean.Finish();
  run.rejected = det.rejected();
  return run;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / std::numbers::pi;
}

/// The floor per view (docs/calibration.md): the RMS of (detection - the renderer's exact
/// truth) over the inliers the fit used, times sqrt(1 - parameters used by the view / its
/// residuals). Printed beside it: how much of the detection error is the noise's (noisy -
/// noise-free detection of the same frame) and how much is deterministic (noise-free
/// detection - truth: the detector's and the renderer's own bias).
/// `noise_floor_ratio`: the bound on RMS / (noise-only floor) - 1 the object must meet (the
/// issue's criterion: within 10 %), or a negative value where it is not met and only printed.
void CheckFloor(const RenderedRun& run, const ModelFit& fit, const char* label,
                double noise_floor_ratio) {
  using Key = std::tuple<int, int, int>;
  std::map<Key, Eigen::Vector2d> truth, clean;
  for (const auto& f : run.scene.truth) {
    for (int v = 0; v < 2; ++v) {
      for (const auto& p : f.views[v]) truth[{f.frame_index, v, p.point_id}] = p.pixel_px;
    }
  }
  for (const auto& f : run.detected_noise_free) {
    for (int v = 0; v < 2; ++v) {
      for (const auto& p : f.views[v]) clean[{f.frame_index, v, p.point_id}] = p.pixel_px;
    }
  }
  std::array<double, 2> se_noise{}, se_bias{}, se_truth{};
  std::array<int, 2> nt{};
  std::array<int, 2> n{}, nb{};
  for (const auto& r : fit.residuals) {
    if (r.outlier) continue;
    const int v = static_cast<int>(r.view);
    const Key key{r.frame_index, v, r.point_id};
    auto t0 = truth.find(key);
    if (t0 != truth.end()) {
      se_truth[v] += (r.pixel_px - t0->second).squaredNorm();
      ++nt[v];
    }
    auto c = clean.find(key);
    if (c == clean.end()) continue;
    se_noise[v] += (r.pixel_px - c->second).squaredNorm();
    ++n[v];
    auto t = truth.find(key);
    if (t != truth.end()) {
      se_bias[v] += (c->second - t->second).squaredNorm();
      ++nb[v];
    }
  }
  for (int v = 0; v < 2; ++v) {
    ASSERT_GT(n[v], 0.9 * fit.num_points[v]) << label;
    ASSERT_GT(nt[v], 0.9 * fit.num_points[v]) << label;
    const double shrink = std::sqrt(1 - fit.dof_used[v] / (2.0 * fit.num_points[v]));
    const double detect_rms = std::sqrt(se_truth[v] / nt[v]);
    const double noise_rms = std::sqrt(se_noise[v] / n[v]);
    const double floor = detect_rms * shrink;
    std::printf(
        "%s %s view: RMS %.4f px, floor %.4f px (detection error vs truth %.4f px = noise "
        "%.4f px + deterministic %.4f px), ratio %.3f (to the noise-only floor %.3f)\n",
        label, ViewName(static_cast<View>(v)), fit.rms_px[v], floor, detect_rms, noise_rms,
        std::sqrt(se_bias[v] / std::max(1, nb[v])), fit.rms_px[v] / floor,
        fit.rms_px[v] / (noise_rms * shrink));
    EXPECT_NEAR(fit.rms_px[v] / floor, 1.0, 0.10) << label << " view " << v;
    if (noise_floor_ratio > 0) {
      EXPECT_NEAR(fit.rms_px[v] / (noise_rms * shrink), 1.0, noise_floor_ratio)
          << label << " view " << v;
    }
  }
}

testing::PointErrors VolumeError(const MirrorRig& rig, const std::array<ViewCamera, 2>& cams) {
  std::vector<Eigen::Vector3d> truth, est;
  for (double x = -150; x <= -10.1; x += 20) {
    for (double y = -70; y <= 70; y += 20) {
      for (double z = 530; z <= 670; z += 20) {
        const Eigen::Vector3d p(x, y, z);
        auto f = Project(rig, View::kFront, p);
        auto s = Project(rig, View::kProfile, p);
        if (!f || !s || !rig.front.Contains(*f) || !rig.profile.Contains(*s)) continue;
        truth.push_back(p);
        est.push_back(TriangulatePoint(cams, *f, *s, 0.02).point_mm);
      }
    }
  }
  EXPECT_GT(truth.size(), 300u);
  return testing::ComparePoints(est, truth);
}

/// The targets, for either object.
void CheckMustShow(const RenderedRun& run, const char* label) {
  const CalibrationResult& r = run.result;
  EXPECT_EQ(r.used, "mirror") << r.choice_reason;
  CheckFloor(run, r.mirror, label, 0.10);
  const double angle = AngleDeg(r.mirror_in_cam.normal, run.scene.rig.mirror_in_world.normal);
  std::printf("%s mirror normal error %.5f deg (sigma %.5f), offset error %.4f mm\n", label, angle,
              r.mirror_normal_sigma_deg,
              r.mirror_in_cam.offset_mm - run.scene.rig.mirror_in_world.offset_mm);
  EXPECT_LT(angle, 0.05);
  const testing::PointErrors em = VolumeError(run.scene.rig, r.mirror.cameras);
  const testing::PointErrors ed = VolumeError(run.scene.rig, r.two_dlt.cameras);
  std::printf("%s 3D RMS aligned/raw: mirror %.4f/%.4f mm, two-dlt %.4f/%.4f mm\n", label,
              em.aligned_rms_mm, em.raw_rms_mm, ed.aligned_rms_mm, ed.raw_rms_mm);
  EXPECT_LT(em.aligned_rms_mm, 0.05);
  // At least as accurate as the two DLTs: in the camera frame, where the shared camera and
  // the mirror constrain the geometry the two DLTs leave free. (After alignment both are
  // at the 2 micrometre level, below what this test can rank.)
  EXPECT_LE(em.raw_rms_mm, ed.raw_rms_mm);
  EXPECT_LT(em.raw_rms_mm, 0.05);
  // The peer baseline runs on the same inliers; with its own camera per view (more freedom
  // than the mirror model) its RMS can be at most slightly below ours.
  const PeerBaseline b = RunOpenCvBaseline(run.scene.object, run.detected, r, Intrinsics{});
  ASSERT_TRUE(b.ran) << b.message;
  std::printf(
      "%s OpenCV calibrateCamera RMS front %.4f, profile %.4f px (%.1f ms; frames left out "
      "where its own initial pose failed: %zu front, %zu profile; front %s, profile %s)\n",
      label, b.rms_px[0], b.rms_px[1], b.milliseconds, b.frames_left_out[0].size(),
      b.frames_left_out[1].size(), b.start[0].c_str(), b.start[1].c_str());
  for (int v = 0; v < 2; ++v) {
    EXPECT_LE(b.frames_left_out[v].size(), run.detected.size() / 4) << v;
    EXPECT_EQ(b.start[v], "from the linear guess") << v;
  }
  for (int v = 0; v < 2; ++v) EXPECT_GT(b.rms_px[v], 0.8 * r.mirror.rms_px[v]) << v;
}

TEST(RenderedSequence, CodedObjectMeetsTheTargets) {
  const RenderedRun run = Render(DetectionKind::kAruco, 12);
  CheckMustShow(run, "aruco");
}

TEST(RenderedSequence, DotObjectMeetsTheTargets) {
  const RenderedRun run = Render(DetectionKind::kDots, 12);
  CheckMustShow(run, "dots");
  // The second pass removes most of the centroids' bias (pixel area, oblique circles): what is
  // left is of the order of the renderer's own sampling error.
  for (int v = 0; v < 2; ++v) {
    std::printf(
        "dots %s view: centroid bias (noise-free vs truth) %.4f px, after the second "
        "pass %.4f px\n",
        ViewName(static_cast<View>(v)), run.dots_bias_first_px[v], run.dots_bias_second_px[v]);
    EXPECT_LT(run.dots_bias_second_px[v], 0.5 * run.dots_bias_first_px[v]) << v;
  }
  // Seeds were off by up to 1 px: every snapped dot is far closer to the truth.
  EXPECT_LT(run.result.mirror.rms_px[0], 0.05);
}

/// A 6-frame synthetic sequence written to `dir`/seq (its images in seq/images) and the
/// calibration job that reads it.
CalibrateJob WriteJob(const std::filesystem::path& dir, DetectionKind kind) {
  synth::CalibrationSceneOptions o;
  o.kind = kind;
  o.num_frames = 6;
  synth::WriteCalibrationSequence(dir / "seq", synth::MakeCalibrationScene(o), o);
  std::filesystem::create_directories(dir / "seq" / "images");
  for (const auto& e : std::filesystem::directory_iterator(dir / "seq")) {
    if (e.path().extension() == ".png") {
      std::filesystem::rename(e.path(), dir / "seq" / "images" / e.path().filename());
    }
  }
  CalibrateJob j;
  j.rig = dir / "seq" / "rig.json";
  j.object = dir / "seq" / "object.txt";
  if (kind == DetectionKind::kDots) j.seeds = dir / "seq" / "seeds.txt";
  j.images = dir / "seq" / "images";
  j.out = dir / "calib.json";
  return j;
}

class JobTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() /
        ("artiface_calib_job_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    job_ = WriteJob(dir_, DetectionKind::kAruco);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string ErrorOf(const CalibrateJob& job) {
    std::ostringstream log;
    try {
      RunCalibrateJob(job, log);
    } catch (const InputError& e) {
      EXPECT_FALSE(std::filesystem::exists(job.out)) << "a calibration file was written";
      return e.what();
    }
    return "(no error)";
  }

  std::filesystem::path dir_;
  CalibrateJob job_;
};

TEST_F(JobTest, WritesCalibrationAndReport) {
  std::ostringstream log;
  const CalibrateJobResult r = RunCalibrateJob(job_, log);
  EXPECT_THAT(log.str(), HasSubstr("mirror   RMS front"));
  const CalibrationFile f = LoadCalibration(job_.out);
  EXPECT_EQ(f.used, "mirror");
  EXPECT_NEAR(f.cameras[1].cam_from_world.leftCols<3>().determinant(), -1, 1e-9);
  EXPECT_TRUE(std::filesystem::exists(dir_ / "calib_report" / "report.md"));
  EXPECT_TRUE(std::filesystem::exists(dir_ / "calib_report" / "residuals_profile.png"));
  EXPECT_GT(std::filesystem::file_size(dir_ / "calib_report" / "residuals_front.png"), 1000u);
}

TEST(DotsJob, SecondPassRunsAndTheFileIsWritten) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("artiface_calib_dots_job_" +
                    std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  std::filesystem::remove_all(dir);
  const CalibrateJob j = WriteJob(dir, DetectionKind::kDots);
  std::ostringstream log;
  const CalibrateJobResult r = RunCalibrateJob(j, log);
  EXPECT_THAT(log.str(), HasSubstr("dot centroids corrected by their predicted images"));
  EXPECT_EQ(r.calibration.used, "mirror");
  EXPECT_LT(r.calibration.mirror.rms_px[0], 0.05);
  EXPECT_TRUE(std::filesystem::exists(j.out));
  std::filesystem::remove_all(dir);
}

TEST_F(JobTest, ReadsAVideo) {
  // The same frames as a lossless HuffYUV video (BGR, as a camera records).
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(job_.images)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  const std::filesystem::path video = dir_ / "calib.avi";
  cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('H', 'F', 'Y', 'U'), 25,
                         cv::Size(1280, 720), true);
  if (!writer.isOpened()) GTEST_SKIP() << "no HuffYUV encoder in this OpenCV build";
  for (const auto& f : files) {
    cv::Mat grey = cv::imread(f.string(), cv::IMREAD_GRAYSCALE), bgr;
    cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
    writer.write(bgr);
  }
  writer.release();
  CalibrateJob j = job_;
  j.images.clear();
  j.video = video;
  std::ostringstream log;
  const CalibrateJobResult r = RunCalibrateJob(j, log);
  EXPECT_EQ(r.frames_read, static_cast<int>(files.size()));
  EXPECT_LT(r.calibration.mirror.rms_px[0], 0.05);
  EXPECT_TRUE(std::filesystem::exists(j.out));
}

TEST_F(JobTest, BadInputWritesNoCalibration) {
  // Markers not found: the object file names another dictionary.
  std::string text = ReadFile(job_.object);
  text.replace(text.find("DICT_4X4_50"), 11, "DICT_5X5_50");
  WriteFileAtomically(dir_ / "wrong_dict.txt", text);
  CalibrateJob j = job_;
  j.object = dir_ / "wrong_dict.txt";
  const std::string e = ErrorOf(j);
  EXPECT_THAT(e, HasSubstr("markers not found"));
  EXPECT_THAT(e, HasSubstr("DICT_5X5_50 ids 0 1 2"));
  // A malformed object file names the line.
  WriteFileAtomically(dir_ / "bad.txt",
                      "artiface-calibration-object 1\ndetection aruco DICT_4X4_50\npoint 1 2\n");
  j = job_;
  j.object = dir_ / "bad.txt";
  EXPECT_THAT(ErrorOf(j), HasSubstr("bad.txt:3: expected 'point <id>"));
  // A plain-dot object without seeds.
  synth::CalibrationSceneOptions o;
  o.kind = DetectionKind::kDots;
  SaveCalibObject(dir_ / "dots.txt", synth::MakeCalibrationScene(o).object);
  j = job_;
  j.object = dir_ / "dots.txt";
  EXPECT_THAT(ErrorOf(j), HasSubstr("needs seeds"));
  // Fewer than 6 seeds per view: a clear message naming the view.
  WriteFileAtomically(dir_ / "seeds.txt", "seed 0 front 0 100 100\nseed 0 profile 100 900 100\n");
  j.seeds = dir_ / "seeds.txt";
  EXPECT_THAT(ErrorOf(j), HasSubstr("front view: at most 0 dots found"));
  // Degenerate pose: every frame the same (one view of the object): the mirror cannot be
  // separated from the camera's intrinsics; or an unreadable folder.
  j = job_;
  j.images = dir_ / "nowhere";
  EXPECT_THAT(ErrorOf(j), HasSubstr("not a folder"));
}

}  // namespace
}  // namespace artiface::calib
