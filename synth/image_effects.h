// The sensor and optics effects of the synthetic station, shared by every renderer (the
// mirrored-face scene and the calibration-object scene) so that both see the same camera:
// lens distortion applied to an ideal pinhole image, lighting gain and drift, Gaussian blur,
// and additive Gaussian sensor noise in grey levels. All are deterministic from a seed.
//
// Order used by the scene renderer (and recommended for any other):
//   1. render the ideal pinhole image (no distortion) of the large surfaces;
//   2. DistortionWarp::Apply (lens distortion);
//   3. draw the small, precisely placed features (beads, dots) directly at their distorted
//      projections (calib::Project), so their truth is not degraded by resampling;
//   4. ApplySensorEffects (lighting gain, blur, noise), in that order.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "calib/camera.h"

namespace artiface::synth {

/// Lens distortion as an image warp: maps an ideal pinhole image (same K, no distortion) to
/// the image the real lens makes. The inverse maps are computed once (by iterating
/// calib::UndistortToNormalised for every output pixel) and reused.
class DistortionWarp {
 public:
  DistortionWarp() = default;
  explicit DistortionWarp(const calib::Intrinsics& camera);

  /// True if the intrinsics have no distortion (Apply then copies).
  bool identity() const { return identity_; }
  /// Writes the distorted image of `ideal` (size width_px x height_px, any type) to `out`
  /// (bilinear interpolation, border replicated). `out` must not alias `ideal`.
  void Apply(const cv::Mat& ideal, cv::Mat& out) const;
  /// The pixel of the ideal image seen at distorted pixel `distorted`.
  static cv::Point2d IdealFromDistorted(const calib::Intrinsics& camera, cv::Point2d distorted);

 private:
  bool identity_ = true;
  cv::Mat map1_, map2_;  // fixed-point maps for cv::remap
};

/// Multiplies every channel by `gain` and adds `offset_grey` (saturating, 8-bit images).
void ApplyLightingGain(cv::Mat& image, double gain, double offset_grey = 0);

/// Slow lighting drift: the gain at frame `frame_index`, 1 + amplitude * sin(2 pi f / period)
/// plus a slower second harmonic; amplitude 0 gives 1.
double LightingDriftGain(int64_t frame_index, double amplitude, double period_frames);

/// Gaussian blur of standard deviation `sigma_px` (no-op if sigma_px <= 0).
void ApplyBlur(cv::Mat& image, double sigma_px);

/// Additive Gaussian noise of standard deviation `sigma_grey` grey levels, independent per
/// pixel and channel, from cv::RNG(seed). Exact but about 15 ms for 1280x720x3: use
/// NoiseTable in loops.
void AddSensorNoiseExact(cv::Mat& image, double sigma_grey, uint64_t seed);

/// Fast sensor noise for 8-bit images: a precomputed table of Gaussian noise (twice the
/// image height), of which each frame adds a window picked from its seed. Within a frame
/// the noise is independent per pixel and channel; between frames windows overlap (a
/// frame's noise is a shifted copy of another's), which no tracker can exploit because the
/// scene moves. About 1 ms for 1280x720x3.
class NoiseTable {
 public:
  NoiseTable() = default;
  /// For images of `rows` x `cols` with `channels` 8-bit channels.
  NoiseTable(int rows, int cols, int channels, double sigma_grey, uint64_t seed);
  double sigma_grey() const { return sigma_grey_; }
  /// Adds the noise window chosen by `frame_seed` (saturating). The image must have the
  /// table's size and channel count.
  void Add(cv::Mat& image, uint64_t frame_seed) const;

 private:
  double sigma_grey_ = 0;
  int rows_ = 0;
  cv::Mat positive_, negative_;  // 8-bit magnitudes of the positive and negative parts
};

/// The effects applied after the image is formed.
struct SensorEffects {
  double noise_sigma_grey = 2.0;
  double blur_sigma_px = 0.6;
  double lighting_gain = 1.0;  // constant part of the gain
  double lighting_drift_amplitude = 0.03;
  double lighting_drift_period_frames = 240;
};

/// Lighting gain (with drift at `frame_index`), then blur, then noise from `noise` if given
/// (and its sigma is positive), else exact noise seeded by `frame_seed`.
void ApplySensorEffects(cv::Mat& image, const SensorEffects& effects, int64_t frame_index,
                        uint64_t frame_seed, const NoiseTable* noise = nullptr);

}  // namespace artiface::synth
