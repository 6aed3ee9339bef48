// Writes a complete synthetic session: the lossless video as the station's recorder would,
// the station files (rig with view regions, bead layout) and the ground truth per frame.
// `artiface synth session` is a thin wrapper around WriteSyntheticSession.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "capture/lossless_codec.h"
#include "synth/scene.h"

namespace artiface::synth {

struct SessionSpec {
  std::filesystem::path out_dir;
  std::vector<std::string> items;  // corpus ids; empty = the whole reference corpus
  int frames_per_item = 24;
  uint64_t seed = 1;
  int width_px = 1280, height_px = 720;
  bool lens_distortion = true;
  double fps = 60;
  capture::Codec codec = capture::Codec::kHuffyuv;
  SceneOptions scene;  // its seed is replaced by `seed`
  BeadLayout layout = DefaultBeadLayout();
  std::function<void(int64_t done, int64_t total)> progress;
};

struct SessionSummary {
  int64_t frames = 0;
  double seconds = 0;
  std::filesystem::path video;
};

/// Writes into spec.out_dir (created if needed): session.afv (+ session.afv.frames.csv),
/// rig.json, beads.json, session.json, truth_points.csv, truth_frames.csv. Refuses (InputError
/// naming the file) if any of them exists already: a session is never overwritten.
SessionSummary WriteSyntheticSession(const SessionSpec& spec);

/// Parses an occlusion option: "skin07:10:20" (hidden in both views, frames 10..20),
/// "skin07:10:20:profile" (one view), or "skin07:lost:30" (falls off at frame 30).
Occlusion ParseOcclusion(const std::string& text);

}  // namespace artiface::synth
