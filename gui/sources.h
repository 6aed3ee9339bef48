// The frame sources the Record page can open, behind one small pair of functions so that the
// live camera backends (capture/devices.h, when it lands) replace them in one place.
// Spec strings: "synthetic" (the synthetic scene as a live camera), "file:PATH" (a .afv
// recording, a folder of images or any video file FFmpeg reads); "v4l2:/dev/videoN",
// "libcamera:ID" and "gige:ADDRESS" are refused with a message until the capture backends
// are merged.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"

namespace artiface::gui {

struct SourceEntry {
  std::string spec;   // what OpenSource takes
  std::string label;  // for the picker
  bool available = true;
  std::string why_not;  // when not available
};

/// The sources there are: the synthetic camera, a file, and every camera device found
/// (listed, and marked unavailable while the live backends are not in this build).
std::vector<SourceEntry> ListSources();

struct SourceOptions {
  double fps = 60;     // synthetic camera: frame rate, paced in real time
  int drop_every = 0;  // synthetic camera: drop one frame after every N (0: never)
  bool real_time = true;
};

/// Opens (but does not start) the source a spec names. Throws CaptureError naming the spec.
std::unique_ptr<capture::FrameSource> OpenSource(const std::string& spec,
                                                 const SourceOptions& options = {});

}  // namespace artiface::gui
