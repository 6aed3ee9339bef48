#include "capture/devices.h"

#include <filesystem>
#include <map>
#include <mutex>

#include "capture/image_sequence_source.h"
#include "capture/recording.h"
#include "capture/video_file_source.h"
#ifdef ARTIFACE_HAVE_ARAVIS
#include "capture/gige_source.h"
#endif
#ifdef ARTIFACE_HAVE_V4L2
#include "capture/v4l2_source.h"
#endif
#ifdef ARTIFACE_HAVE_LIBCAMERA
#include "capture/libcamera_source.h"
#endif

namespace artiface::capture {

namespace {

struct Scheme {
  SourceFactory factory;
  DeviceLister lister;
};

std::mutex& RegistryMutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, Scheme>& Registry() {
  static std::map<std::string, Scheme> r;
  return r;
}

const char* const kBuiltIn[] = {"v4l2", "libcamera", "gige", "file"};

bool Compiled(const std::string& scheme) {
#ifdef ARTIFACE_HAVE_V4L2
  if (scheme == "v4l2") return true;
#endif
#ifdef ARTIFACE_HAVE_LIBCAMERA
  if (scheme == "libcamera") return true;
#endif
#ifdef ARTIFACE_HAVE_ARAVIS
  if (scheme == "gige") return true;
#endif
  return scheme == "file";
}

std::unique_ptr<FrameSource> OpenFile(const std::string& target, const CameraControls& controls) {
  const std::filesystem::path p(target);
  std::unique_ptr<FrameSource> src;
  if (std::filesystem::is_directory(p)) {
    src = std::make_unique<ImageSequenceSource>(
        ImageSequenceSource::FromFolder(p, ".png", controls.fps.value_or(60.0)));
  } else if (p.extension() == ".afv") {
    src = std::make_unique<RecordingReader>(p);
  } else {
    src = std::make_unique<VideoFileSource>(p);
  }
  src->Open();
  return src;
}

}  // namespace

void RegisterSourceScheme(const std::string& scheme, SourceFactory factory, DeviceLister lister) {
  std::lock_guard lock(RegistryMutex());
  Registry()[scheme] = Scheme{std::move(factory), std::move(lister)};
}

std::vector<std::string> AvailableBackends() {
  std::vector<std::string> out;
  for (const char* s : kBuiltIn)
    if (Compiled(s)) out.emplace_back(s);
  std::lock_guard lock(RegistryMutex());
  for (const auto& [name, scheme] : Registry()) out.push_back(name);
  return out;
}

SourceSpec ParseSourceSpec(const std::string& spec) {
  const auto colon = spec.find(':');
  SourceSpec s;
  s.scheme = spec.substr(0, colon);
  s.target = colon == std::string::npos ? std::string() : spec.substr(colon + 1);
  bool known = false;
  for (const char* b : kBuiltIn) known = known || s.scheme == b;
  {
    std::lock_guard lock(RegistryMutex());
    known = known || Registry().count(s.scheme) > 0;
  }
  if (!known) {
    std::string list;
    for (const auto& b : AvailableBackends()) list += (list.empty() ? "" : ", ") + b;
    throw InputError("source '" + spec + "': unknown kind '" + s.scheme + "' (known: " + list +
                     "; e.g. v4l2:/dev/video0, libcamera:ID, gige:192.168.1.20, file:take.afv, "
                     "synthetic)");
  }
  if (s.target.empty() &&
      (s.scheme == "v4l2" || s.scheme == "libcamera" || s.scheme == "gige" || s.scheme == "file")) {
    throw InputError("source '" + spec + "': '" + s.scheme + ":' needs a device or path after ':'");
  }
  return s;
}

std::unique_ptr<FrameSource> OpenSource(const std::string& spec, const CameraControls& controls) {
  const SourceSpec s = ParseSourceSpec(spec);
  {
    std::unique_lock lock(RegistryMutex());
    auto it = Registry().find(s.scheme);
    if (it != Registry().end()) {
      SourceFactory f = it->second.factory;
      lock.unlock();
      return f(s.target, controls);
    }
  }
  if (!Compiled(s.scheme)) {
    throw InputError("source '" + spec + "': this build has no " + s.scheme +
                     " backend (configure with -DARTIFACE_WITH_" +
                     (s.scheme == "gige"   ? std::string("ARAVIS")
                      : s.scheme == "v4l2" ? std::string("V4L2")
                                           : std::string("LIBCAMERA")) +
                     "=ON)");
  }
  if (s.scheme == "file") return OpenFile(s.target, controls);
  std::unique_ptr<LiveCamera> cam;
#ifdef ARTIFACE_HAVE_ARAVIS
  if (s.scheme == "gige") cam = std::make_unique<GigeSource>(s.target, controls);
#endif
#ifdef ARTIFACE_HAVE_V4L2
  if (s.scheme == "v4l2") cam = std::make_unique<V4l2Source>(s.target, controls);
#endif
#ifdef ARTIFACE_HAVE_LIBCAMERA
  if (s.scheme == "libcamera") cam = std::make_unique<LibcameraSource>(s.target, controls);
#endif
  cam->Open();
  return cam;
}

DeviceListing ListDevices() {
  DeviceListing out;
  auto run = [&](const char* backend, auto&& lister) {
    try {
      for (auto& d : lister()) out.devices.push_back(std::move(d));
    } catch (const std::exception& e) {
      out.notes.push_back(std::string(backend) + ": " + e.what());
    }
  };
  for (const char* b : kBuiltIn) {
    if (std::string(b) == "file") continue;
    if (!Compiled(b)) out.notes.push_back(std::string(b) + ": not in this build");
  }
#ifdef ARTIFACE_HAVE_V4L2
  run("v4l2", [] { return ListV4l2Devices(); });
#endif
#ifdef ARTIFACE_HAVE_LIBCAMERA
  run("libcamera", [] { return ListLibcameraCameras(); });
#endif
#ifdef ARTIFACE_HAVE_ARAVIS
  run("gige", [] { return ListGigeCameras(); });
#endif
  std::vector<std::pair<std::string, DeviceLister>> listers;
  {
    std::lock_guard lock(RegistryMutex());
    for (const auto& [name, scheme] : Registry())
      if (scheme.lister) listers.emplace_back(name, scheme.lister);
  }
  for (auto& [name, lister] : listers) run(name.c_str(), lister);
  return out;
}

}  // namespace artiface::capture
