#include "synth/image_effects.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "util/error.h"

namespace artiface::synth {

DistortionWarp::DistortionWarp(const calib::Intrinsics& camera) {
  identity_ =
      camera.k1 == 0 && camera.k2 == 0 && camera.p1 == 0 && camera.p2 == 0 && camera.k3 == 0;
  if (identity_) return;
  cv::Mat mapx(camera.height_px, camera.width_px, CV_32FC1);
  cv::Mat mapy(camera.height_px, camera.width_px, CV_32FC1);
  for (int v = 0; v < camera.height_px; ++v) {
    float* px = mapx.ptr<float>(v);
    float* py = mapy.ptr<float>(v);
    for (int u = 0; u < camera.width_px; ++u) {
      const cv::Point2d ideal = IdealFromDistorted(camera, cv::Point2d(u, v));
      px[u] = static_cast<float>(ideal.x);
      py[u] = static_cast<float>(ideal.y);
    }
  }
  cv::convertMaps(mapx, mapy, map1_, map2_, CV_16SC2);
}

cv::Point2d DistortionWarp::IdealFromDistorted(const calib::Intrinsics& camera,
                                               cv::Point2d distorted) {
  const Eigen::Vector2d n =
      calib::UndistortToNormalised(camera, Eigen::Vector2d(distorted.x, distorted.y));
  return {camera.fx_px * n.x() + camera.cx_px, camera.fy_px * n.y() + camera.cy_px};
}

void DistortionWarp::Apply(const cv::Mat& ideal, cv::Mat& out) const {
  ARTIFACE_CHECK(ideal.data != out.data || ideal.empty());
  if (identity_) {
    ideal.copyTo(out);
    return;
  }
  cv::remap(ideal, out, map1_, map2_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
}

void ApplyLightingGain(cv::Mat& image, double gain, double offset_grey) {
  if (gain == 1.0 && offset_grey == 0.0) return;
  image.convertTo(image, -1, gain, offset_grey);
}

double LightingDriftGain(int64_t frame_index, double amplitude, double period_frames) {
  if (amplitude == 0 || period_frames <= 0) return 1.0;
  const double phase = 2 * std::numbers::pi * static_cast<double>(frame_index) / period_frames;
  return 1.0 + amplitude * (0.8 * std::sin(phase) + 0.2 * std::sin(0.37 * phase + 1.0));
}

void ApplyBlur(cv::Mat& image, double sigma_px) {
  if (sigma_px <= 0) return;
  const int half = std::max(1, static_cast<int>(std::ceil(3 * sigma_px)));
  cv::GaussianBlur(image, image, cv::Size(2 * half + 1, 2 * half + 1), sigma_px, sigma_px,
                   cv::BORDER_REPLICATE);
}

void AddSensorNoiseExact(cv::Mat& image, double sigma_grey, uint64_t seed) {
  if (sigma_grey <= 0) return;
  cv::Mat noise(image.size(), CV_MAKETYPE(CV_32F, image.channels()));
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma_grey);
  cv::Mat sum;
  image.convertTo(sum, CV_MAKETYPE(CV_32F, image.channels()));
  sum += noise;
  sum.convertTo(image, image.type());
}

NoiseTable::NoiseTable(int rows, int cols, int channels, double sigma_grey, uint64_t seed)
    : sigma_grey_(sigma_grey), rows_(rows) {
  ARTIFACE_CHECK(rows > 0 && cols > 0 && channels >= 1 && channels <= 4);
  if (sigma_grey <= 0) return;
  cv::Mat noise(2 * rows, cols, CV_MAKETYPE(CV_32F, channels));
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma_grey);
  cv::Mat pos = cv::max(noise, 0.0);
  cv::Mat neg = cv::max(-noise, 0.0);
  // Round each part to the nearest grey level (the sum of both rounded parts has the same
  // variance as the rounded noise to within the quantisation).
  pos.convertTo(positive_, CV_MAKETYPE(CV_8U, channels));
  neg.convertTo(negative_, CV_MAKETYPE(CV_8U, channels));
}

void NoiseTable::Add(cv::Mat& image, uint64_t frame_seed) const {
  if (sigma_grey_ <= 0) return;
  ARTIFACE_CHECK(image.rows == rows_ && image.cols == positive_.cols &&
                 image.type() == positive_.type());
  // SplitMix64 of the seed picks the window.
  uint64_t z = frame_seed + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  const int offset = static_cast<int>(z % static_cast<uint64_t>(rows_ + 1));
  const cv::Range window(offset, offset + rows_);
  cv::add(image, positive_.rowRange(window), image);
  cv::subtract(image, negative_.rowRange(window), image);
}

void ApplySensorEffects(cv::Mat& image, const SensorEffects& effects, int64_t frame_index,
                        uint64_t frame_seed, const NoiseTable* noise) {
  const double gain =
      effects.lighting_gain * LightingDriftGain(frame_index, effects.lighting_drift_amplitude,
                                                effects.lighting_drift_period_frames);
  ApplyLightingGain(image, gain);
  ApplyBlur(image, effects.blur_sigma_px);
  if (noise != nullptr && noise->sigma_grey() > 0) {
    noise->Add(image, frame_seed);
  } else {
    AddSensorNoiseExact(image, effects.noise_sigma_grey, frame_seed);
  }
}

}  // namespace artiface::synth
