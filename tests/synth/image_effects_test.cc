#include "synth/image_effects.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace artiface::synth {
namespace {

calib::Intrinsics DistortedCamera() {
  calib::Intrinsics k;
  k.width_px = 320;
  k.height_px = 180;
  k.fx_px = k.fy_px = 300;
  k.cx_px = 160;
  k.cy_px = 90;
  k.k1 = -0.15;
  k.k2 = 0.04;
  k.p1 = 0.001;
  k.p2 = -0.0008;
  return k;
}

TEST(DistortionWarp, MovesAnIdealDotToItsDistortedProjection) {
  const calib::Intrinsics k = DistortedCamera();
  const DistortionWarp warp(k);
  ASSERT_FALSE(warp.identity());
  // A dot in the ideal image at normalised point n lands at DistortAndMap(k, n).
  const Eigen::Vector2d n(-0.4, 0.22);
  const cv::Point2d ideal(k.fx_px * n.x() + k.cx_px, k.fy_px * n.y() + k.cy_px);
  cv::Mat img(k.height_px, k.width_px, CV_32FC1, cv::Scalar(0));
  cv::circle(img, cv::Point(cvRound(ideal.x * 16), cvRound(ideal.y * 16)), 4 * 16, cv::Scalar(1),
             cv::FILLED, cv::LINE_AA, 4);
  cv::Mat out;
  warp.Apply(img, out);
  const cv::Moments m = cv::moments(out);
  const Eigen::Vector2d expected = calib::DistortAndMap(k, n);
  EXPECT_NEAR(m.m10 / m.m00, expected.x(), 0.05);
  EXPECT_NEAR(m.m01 / m.m00, expected.y(), 0.05);
  // And the dot really moved (the test is not trivially satisfied).
  EXPECT_GT((expected - Eigen::Vector2d(ideal.x, ideal.y)).norm(), 2.0);
}

TEST(NoiseTable, HasTheRequestedSigmaAndIsDeterministic) {
  const NoiseTable table(120, 160, 3, 2.0, 7);
  cv::Mat a(120, 160, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::Mat b = a.clone();
  cv::Mat c = a.clone();
  table.Add(a, 11);
  table.Add(b, 11);
  table.Add(c, 12);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0);
  cv::Scalar mean, stddev;
  cv::meanStdDev(a.reshape(1), mean, stddev);
  EXPECT_NEAR(mean[0], 128.0, 0.1);
  EXPECT_NEAR(stddev[0], 2.0, 0.15);
}

TEST(SensorEffects, ExactNoiseSigmaAndLightingGain) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(100, 100, 100));
  SensorEffects fx;
  fx.blur_sigma_px = 0;
  fx.noise_sigma_grey = 3.0;
  fx.lighting_gain = 1.2;
  fx.lighting_drift_amplitude = 0;
  ApplySensorEffects(img, fx, 0, 5);
  cv::Scalar mean, stddev;
  cv::meanStdDev(img.reshape(1), mean, stddev);
  EXPECT_NEAR(mean[0], 120.0, 0.2);
  EXPECT_NEAR(stddev[0], 3.0, 0.2);
  EXPECT_DOUBLE_EQ(LightingDriftGain(17, 0, 100), 1.0);
  EXPECT_NE(LightingDriftGain(17, 0.05, 100), 1.0);
}

}  // namespace
}  // namespace artiface::synth
