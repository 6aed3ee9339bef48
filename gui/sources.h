// The frame sources the Record page can open. Spec strings: "synthetic" (the synthetic scene
// as a live camera, with the page's frame rate and drop options), "file:PATH" (a .afv
// recording, a folder of images or any video file FFmpeg reads), and the cameras the
// capture backends list (capture/devices.h: "v4l2:/dev/videoN", "libcamera:ID",
// "gige:ADDRESS"), opened through capture::OpenSource.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/live_camera.h"

namespace artiface::gui {

struct SourceEntry {
  std::string spec;   // what OpenSource takes
  std::string label;  // for the picker
  bool available = true;
  std::string why_not;  // when not available
};

/// The sources there are: the synthetic camera, a file, and every camera the capture
/// backends find (capture::ListDevices).
std::vector<SourceEntry> ListSources();

struct SourceOptions {
  double fps = 60;     // synthetic camera: frame rate, paced in real time
  int drop_every = 0;  // synthetic camera: drop one frame after every N (0: never)
  bool real_time = true;
  /// Cameras (v4l2:, libcamera:, gige:): the format and controls applied when the camera is
  /// opened; unset ones keep the camera's. A control the camera does not offer, or a value
  /// out of its range, is an error naming the camera and the control.
  capture::CameraControls controls;
};

/// Opens (but does not start) the source a spec names. Throws CaptureError naming the spec.
std::unique_ptr<capture::FrameSource> OpenSource(const std::string& spec,
                                                 const SourceOptions& options = {});

}  // namespace artiface::gui
