// Proposing each item's representative frame: the middle of the steadiest stretch of a
// take (the sustained plateau of an articulation).
#pragma once

#include <optional>
#include <vector>

namespace artiface::pipeline {

struct SteadyFrame {
  int frame = -1;        ///< index into the given frames
  double motion_mm = 0;  ///< RMS motion per point and frame over the window
};

/// The frame at the centre of the window of `window` consecutive usable frames with the
/// least motion: the RMS over points and consecutive frame pairs of the 3D displacement.
/// `frames[i]` holds 3 coordinates per point (NaN = missing; a point missing in either
/// frame of a pair is skipped); `usable[i]` false (rejected, flagged) excludes a frame and
/// breaks windows. Returns nothing if no window of that length exists.
std::optional<SteadyFrame> SteadiestFrame(const std::vector<std::vector<double>>& frames,
                                          const std::vector<bool>& usable, int window);

}  // namespace artiface::pipeline
