// Test fixture for the GigE Vision backend: Aravis's fake GigE camera, served in-process on
// a private loopback (a network namespace of this process), whose fill-pattern callback
// serves frames of the synthetic scene. Every served frame carries its counter in its first
// four bytes, so a received frame says which frame it is and can be compared with what was
// served byte by byte.
#pragma once

#include <atomic>
#include <cerrno>
#include <cstring>
#include <memory>
#include <net/if.h>
#include <sched.h>
#include <string>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>
#include <vector>

#include <arv.h>
#include <opencv2/imgproc.hpp>

#include "synth/articulation.h"
#include "synth/scene.h"

namespace artiface::capture::testing {

/// Moves this process into a network namespace of its own with the loopback up, so that the
/// fake camera's port 3956 on 127.0.0.1 collides with nothing (parallel tests, a real camera).
/// Call while the process has a single thread. Returns false with `why` if not permitted.
inline bool EnterPrivateNetwork(std::string* why) {
  if (unshare(CLONE_NEWNET) != 0) {
    *why = std::string("unshare(CLONE_NEWNET) failed: ") + std::strerror(errno) +
           " (needs root or CAP_SYS_ADMIN; the GigE tests run the fake camera on a private "
           "loopback)";
    return false;
  }
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  bool ok = s >= 0 && ioctl(s, SIOCGIFFLAGS, &ifr) == 0;
  ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP);
  ok = ok && ioctl(s, SIOCSIFFLAGS, &ifr) == 0;
  if (s >= 0) close(s);
  if (!ok) *why = std::string("cannot bring the private loopback up: ") + std::strerror(errno);
  return ok;
}

/// Frames of the synthetic scene (BGR, `width` x `height`), rendered once.
inline std::vector<cv::Mat> SceneFrames(int width, int height, int count) {
  synth::SceneOptions so;
  const synth::SceneRenderer renderer(synth::DefaultRig(width, height), synth::DefaultBeadLayout(),
                                      so);
  std::vector<std::string> items;
  for (const auto& it : synth::ReferenceCorpus()) items.push_back(it.id);
  auto session = synth::GenerateSession(items, 6, 1);
  std::vector<cv::Mat> out;
  for (int i = 0; i < count; ++i) {
    cv::Mat bgr;
    // Spread the frames over the session so that consecutive ones differ.
    const auto k = static_cast<size_t>(i * 7) % session.size();
    renderer.Render(static_cast<int64_t>(k), session[k], bgr);
    out.push_back(bgr);
  }
  return out;
}

class SceneGigeCamera {
 public:
  /// Serves `scene` (BGR frames of one size; the sensor wraps around them for larger ROIs).
  SceneGigeCamera(std::vector<cv::Mat> scene, std::string address = "127.0.0.1",
                  std::string serial = "ARTIFACE01")
      : scene_(std::move(scene)), address_(std::move(address)), serial_(std::move(serial)) {
    for (const auto& bgr : scene_) {
      cv::Mat rgb, grey;
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
      rgb_.push_back(rgb);
      grey_.push_back(grey);
    }
    Serve();
  }
  ~SceneGigeCamera() { Unplug(); }

  bool running() const { return gv_ && arv_gv_fake_camera_is_running(gv_); }
  /// The camera disappears (its server stops: no more answers, no more frames).
  void Unplug() {
    if (gv_) g_object_unref(gv_);
    gv_ = nullptr;
  }
  /// The camera comes back on the same address.
  void PlugIn() {
    if (!gv_) Serve();
  }
  /// Packets lost per packet sent (the fake camera drops them; it never resends).
  void SetPacketLoss(double ratio) { g_object_set(gv_, "gvsp-lost-ratio", ratio, nullptr); }
  const std::string& address() const { return address_; }
  const std::string& serial() const { return serial_; }
  int64_t frames_served() const { return served_.load(); }

  /// Writes the frame straight into the camera's buffer (no allocation: the callback runs
  /// once per frame at up to hundreds of frames per second).
  void ServeInto(uint8_t* p, uint32_t counter, int x0, int y0, int w, int h,
                 ArvPixelFormat fmt) const {
    const int bpp = fmt == ARV_PIXEL_FORMAT_RGB_8_PACKED ? 3 : 1;
    const cv::Mat& src = bpp == 3 ? rgb_[counter % rgb_.size()] : grey_[counter % grey_.size()];
    const size_t bytes = static_cast<size_t>(w) * static_cast<size_t>(h) * bpp;
    if (x0 == 0 && y0 == 0 && w == src.cols && h == src.rows && src.isContinuous()) {
      std::memcpy(p, src.data, bytes);
    } else {
      const std::vector<uint8_t> v = Served(counter, x0, y0, w, h, fmt);
      std::memcpy(p, v.data(), bytes);
    }
    std::memcpy(p, &counter, 4);
  }
  /// The bytes the camera served as frame `counter` for the region and pixel format.
  std::vector<uint8_t> Served(uint32_t counter, int x0, int y0, int w, int h,
                              ArvPixelFormat fmt) const {
    const int bpp = fmt == ARV_PIXEL_FORMAT_RGB_8_PACKED ? 3 : 1;
    std::vector<uint8_t> out(static_cast<size_t>(w) * static_cast<size_t>(h) * bpp);
    const cv::Mat& src = bpp == 3 ? rgb_[counter % rgb_.size()] : grey_[counter % grey_.size()];
    if (x0 == 0 && y0 == 0 && w == src.cols && h == src.rows && src.isContinuous()) {
      std::memcpy(out.data(), src.data, out.size());  // the whole sensor: one copy
      std::memcpy(out.data(), &counter, 4);
      return out;
    }
    for (int y = 0; y < h; ++y) {
      const uint8_t* row = src.ptr((y0 + y) % src.rows);
      uint8_t* d = out.data() + static_cast<size_t>(y) * w * bpp;
      for (int x = 0; x < w; ++x) {
        const uint8_t* s = row + static_cast<size_t>((x0 + x) % src.cols) * bpp;
        for (int c = 0; c < bpp; ++c) d[x * bpp + c] = s[c];
      }
    }
    std::memcpy(out.data(), &counter, 4);
    return out;
  }

 private:
  void Serve() {
    gv_ = arv_gv_fake_camera_new(address_.c_str(), serial_.c_str());
    if (gv_ && arv_gv_fake_camera_is_running(gv_)) {
      arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(gv_), &Fill, this);
    }
  }
  static void Fill(ArvBuffer* buffer, void* self_ptr, guint32 /*exposure*/, guint32 /*gain*/,
                   ArvPixelFormat fmt) {
    auto* self = static_cast<SceneGigeCamera*>(self_ptr);
    gint x0 = 0, y0 = 0, w = 0, h = 0;
    arv_buffer_get_image_region(buffer, &x0, &y0, &w, &h);
    size_t size = 0;
    auto* p = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
    const auto counter = static_cast<uint32_t>(self->served_.fetch_add(1));
    if (fmt != ARV_PIXEL_FORMAT_RGB_8_PACKED && fmt != ARV_PIXEL_FORMAT_MONO_8) return;
    // The buffer was allocated for the payload (w x h x bytes per pixel); the size reported
    // at this point is 0.
    self->ServeInto(p, counter, x0, y0, w, h, fmt);
  }

  std::vector<cv::Mat> scene_, rgb_, grey_;
  std::string address_, serial_;
  ArvGvFakeCamera* gv_ = nullptr;
  std::atomic<int64_t> served_{0};
};

/// The counter a received station frame carries (bgr24 from RGB8, gray8 from Mono8).
inline uint32_t CounterOf(const cv::Mat& image) {
  uint8_t b[4];
  if (image.channels() == 3) {
    const auto* p = image.ptr<cv::Vec3b>(0);
    b[0] = p[0][2];
    b[1] = p[0][1];
    b[2] = p[0][0];
    b[3] = p[1][2];
  } else {
    std::memcpy(b, image.ptr(0), 4);
  }
  uint32_t c;
  std::memcpy(&c, b, 4);
  return c;
}

/// Number of pixels of a station frame that differ from the served bytes.
inline int64_t PixelsDiffering(const cv::Mat& image, const std::vector<uint8_t>& served) {
  int64_t n = 0;
  const int bpp = image.channels();
  for (int y = 0; y < image.rows; ++y) {
    const uint8_t* r = image.ptr(y);
    const uint8_t* s = served.data() + static_cast<size_t>(y) * image.cols * bpp;
    for (int x = 0; x < image.cols; ++x) {
      bool same = true;
      if (bpp == 3) {
        same = r[3 * x] == s[3 * x + 2] && r[3 * x + 1] == s[3 * x + 1] && r[3 * x + 2] == s[3 * x];
      } else {
        same = r[x] == s[x];
      }
      n += same ? 0 : 1;
    }
  }
  return n;
}

}  // namespace artiface::capture::testing
