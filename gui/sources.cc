#include "gui/sources.h"

#include <algorithm>
#include <filesystem>

#include "capture/devices.h"
#include "capture/image_sequence_source.h"
#include "capture/recording.h"
#include "capture/video_file_source.h"
#include "synth/articulation.h"
#include "synth/live_source.h"
#include "synth/scene.h"

namespace artiface::gui {

namespace fs = std::filesystem;

std::vector<SourceEntry> ListSources() {
  std::vector<SourceEntry> out;
  out.push_back({"synthetic", "Synthetic camera (the synthetic face scene)", true, ""});
  out.push_back({"file:", "File: a recording (.afv), a video or an image folder", true, ""});
  const capture::DeviceListing listing = capture::ListDevices();
  for (const auto& d : listing.devices) {
    if (d.backend == "synthetic") continue;  // the first entry
    out.push_back({d.spec,
                   d.backend + ": " + d.name + (d.details.empty() ? "" : " (" + d.details + ")"),
                   true, ""});
  }
  return out;
}

std::unique_ptr<capture::FrameSource> OpenSource(const std::string& spec,
                                                 const SourceOptions& options) {
  if (spec == "synthetic") {
    auto renderer = std::make_shared<synth::SceneRenderer>(
        synth::DefaultRig(), synth::DefaultBeadLayout(), synth::SceneOptions{});
    std::vector<std::string> items;
    for (const auto& it : synth::ReferenceCorpus()) items.push_back(it.id);
    synth::LiveSourceOptions lo;
    lo.fps = options.fps;
    lo.real_time = options.real_time;
    lo.drop_every = options.drop_every;
    auto src = std::make_unique<synth::SyntheticCameraSource>(
        renderer, synth::GenerateSession(items, 60, 1), lo);
    src->Open();
    return src;
  }
  if (spec.rfind("file:", 0) == 0) {
    const fs::path path = spec.substr(5);
    if (path.empty())
      throw capture::CaptureError("source '" + spec + "': give a file after 'file:'");
    if (!fs::exists(path)) throw capture::CaptureError(path.string() + ": no such file or folder");
    std::unique_ptr<capture::FrameSource> src;
    if (fs::is_directory(path)) {
      src = std::make_unique<capture::ImageSequenceSource>(
          capture::ImageSequenceSource::FromFolder(path, ".png", options.fps));
    } else if (path.extension() == ".afv") {
      src = std::make_unique<capture::RecordingReader>(path);
    } else {
      src = std::make_unique<capture::VideoFileSource>(path);
    }
    src->Open();
    return src;
  }
  for (const char* prefix : {"v4l2:", "libcamera:", "gige:"}) {
    if (spec.rfind(prefix, 0) == 0) {
      auto src = capture::OpenSource(spec, options.controls);
      src->Open();
      return src;
    }
  }
  throw capture::CaptureError(
      "source '" + spec +
      "': unknown; use synthetic, file:PATH, v4l2:/dev/videoN, libcamera:ID or gige:ADDRESS");
}

}  // namespace artiface::gui
