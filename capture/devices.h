// The cameras of every backend, and opening a frame source from a spec string.
//
//   v4l2:/dev/videoN        a V4L2 capture device (UVC webcams, capture cards)
//   libcamera:ID            a camera behind libcamera (ID as `artiface devices` lists it)
//   gige:ADDRESS            a GigE Vision camera by IP address or Aravis device id
//   file:PATH               a recording (.afv), any video FFmpeg reads, or a folder of PNGs
//   synthetic               the synthetic scene as a live camera (registered by synth/)
//
// Backends left out of the build (ARTIFACE_WITH_V4L2/_LIBCAMERA/_ARAVIS=OFF) say so when a
// spec names them. The API is stable: the GUI and the CLI call it.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/live_camera.h"

namespace artiface::capture {

/// One camera found by a backend.
struct DeviceInfo {
  std::string spec;     // what OpenSource() takes: "v4l2:/dev/video0"
  std::string backend;  // "v4l2", "libcamera", "gige", "synthetic"
  std::string name;     // the device's own name (card, model, vendor + model)
  std::string details;  // formats, sizes, address, serial number
};

struct DeviceListing {
  std::vector<DeviceInfo> devices;
  /// One line per backend that could not list (not built, no permission, library error).
  std::vector<std::string> notes;
};

/// Lists the cameras of every backend. Never throws: a failing backend becomes a note.
DeviceListing ListDevices();

/// The backends of this build ("v4l2", "libcamera", "gige", "file", and registered schemes).
std::vector<std::string> AvailableBackends();

/// A spec split at the first ':' ("synthetic" has no target).
struct SourceSpec {
  std::string scheme, target;
};
/// Throws InputError naming the spec if it has no known scheme or lacks its target.
SourceSpec ParseSourceSpec(const std::string& spec);

/// Creates the source a spec names and opens it (Open() called, controls applied). Live
/// cameras are returned as LiveCamera (dynamic_cast to reach stats() and Close()). Throws
/// InputError for a bad spec, CaptureError if the device cannot be opened.
std::unique_ptr<FrameSource> OpenSource(const std::string& spec,
                                        const CameraControls& controls = {});

/// Adds a scheme implemented outside capture/ (synth/ registers "synthetic"): a factory
/// (given the target after ':' and the controls; returns an opened source) and an optional
/// lister. Registering a scheme again replaces it.
using SourceFactory =
    std::function<std::unique_ptr<FrameSource>(const std::string& target, const CameraControls&)>;
using DeviceLister = std::function<std::vector<DeviceInfo>()>;
void RegisterSourceScheme(const std::string& scheme, SourceFactory factory,
                          DeviceLister lister = {});

}  // namespace artiface::capture
