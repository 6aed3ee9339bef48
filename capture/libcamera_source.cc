#include "capture/libcamera_source.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <sys/mman.h>

#include <libcamera/libcamera.h>

namespace artiface::capture {

namespace lc = libcamera;

namespace {

// libcamera names formats as DRM does: BGR888 is the byte order R, G, B in memory.
bool LayoutOf(const lc::PixelFormat& f, RawLayout* l) {
  if (f == lc::formats::RGB888)
    *l = RawLayout::kBgr24;
  else if (f == lc::formats::BGR888)
    *l = RawLayout::kRgb24;
  else if (f == lc::formats::XRGB8888 || f == lc::formats::ARGB8888)
    *l = RawLayout::kBgrx32;
  else if (f == lc::formats::XBGR8888 || f == lc::formats::ABGR8888)
    *l = RawLayout::kXbgr32Rgb;
  else if (f == lc::formats::YUYV)
    *l = RawLayout::kYuyv;
  else if (f == lc::formats::UYVY)
    *l = RawLayout::kUyvy;
  else if (f == lc::formats::YVYU)
    *l = RawLayout::kYvyu;
  else if (f == lc::formats::VYUY)
    *l = RawLayout::kVyuy;
  else if (f == lc::formats::NV12)
    *l = RawLayout::kNv12;
  else if (f == lc::formats::NV21)
    *l = RawLayout::kNv21;
  else if (f == lc::formats::YUV420)
    *l = RawLayout::kYuv420;
  else if (f == lc::formats::YVU420)
    *l = RawLayout::kYvu420;
  else if (f == lc::formats::R8)
    *l = RawLayout::kGray8;
  else if (f == lc::formats::SRGGB8)
    *l = RawLayout::kBayerRggb8;
  else if (f == lc::formats::SBGGR8)
    *l = RawLayout::kBayerBggr8;
  else if (f == lc::formats::SGRBG8)
    *l = RawLayout::kBayerGrbg8;
  else if (f == lc::formats::SGBRG8)
    *l = RawLayout::kBayerGbrg8;
  else if (f == lc::formats::MJPEG)
    *l = RawLayout::kMjpeg;
  else
    return false;
  return true;
}

// One camera manager per process (libcamera allows one): shared by the sources and the
// listing, stopped when the last user lets go.
std::shared_ptr<lc::CameraManager> Manager() {
  static std::mutex m;
  static std::weak_ptr<lc::CameraManager> weak;
  std::lock_guard lock(m);
  if (auto cm = weak.lock()) return cm;
  auto cm = std::shared_ptr<lc::CameraManager>(new lc::CameraManager, [](lc::CameraManager* p) {
    p->stop();
    delete p;
  });
  if (const int r = cm->start(); r != 0) {
    throw CaptureError("libcamera: the camera manager does not start (error " + std::to_string(r) +
                       ")");
  }
  weak = cm;
  return cm;
}

}  // namespace

struct LibcameraSource::Impl {
  std::shared_ptr<lc::CameraManager> manager;
  std::shared_ptr<lc::Camera> camera;
  std::unique_ptr<lc::CameraConfiguration> config;
  std::unique_ptr<lc::FrameBufferAllocator> allocator;
  std::vector<std::unique_ptr<lc::Request>> requests;
  std::map<const lc::FrameBuffer*, std::pair<uint8_t*, size_t>> mapped;  // whole mapping
  lc::ControlList start_controls;
  lc::Stream* stream = nullptr;
  bool acquired = false, streaming = false;
  std::mutex mutex;
  std::condition_variable done_cv;
  std::deque<lc::Request*> done;
  LibcameraSource* owner = nullptr;

  void OnRequestCompleted(lc::Request* r) {
    {
      std::lock_guard lock(mutex);
      done.push_back(r);
    }
    done_cv.notify_one();
  }
  void OnDisconnected() {
    owner->MarkDisconnected("the camera was unplugged (libcamera: disconnected)");
    done_cv.notify_all();
  }
};

std::vector<DeviceInfo> ListLibcameraCameras() {
  auto cm = Manager();
  std::vector<DeviceInfo> out;
  for (const auto& cam : cm->cameras()) {
    DeviceInfo d;
    d.spec = "libcamera:" + cam->id();
    d.backend = "libcamera";
    const auto& props = cam->properties();
    const auto model = props.get(lc::properties::Model);
    d.name = model ? *model : cam->id();
    d.details = "libcamera " + lc::CameraManager::version();
    out.push_back(std::move(d));
  }
  return out;
}

LibcameraSource::LibcameraSource(std::string id, CameraControls controls,
                                 LibcameraSourceOptions options)
    : id_(std::move(id)),
      controls_(std::move(controls)),
      options_(options),
      impl_(std::make_unique<Impl>()) {
  impl_->owner = this;
}

LibcameraSource::~LibcameraSource() { Close(); }

std::string LibcameraSource::Describe() const { return "libcamera camera '" + id_ + "'"; }

void LibcameraSource::Open() {
  if (impl_->camera) return;
  ClearDisconnected();
  impl_->manager = Manager();
  {
    // The list holds camera references: it must be gone before the manager may stop.
    std::string list;
    {
      const auto cams = impl_->manager->cameras();
      if (id_.empty() || id_ == "0") {
        if (!cams.empty()) {
          impl_->camera = cams.front();
          id_ = impl_->camera->id();
        }
      } else {
        impl_->camera = impl_->manager->get(id_);
      }
      for (const auto& c : cams) list += " '" + c->id() + "'";
    }
    if (!impl_->camera) {
      impl_->manager.reset();
      throw CaptureError(Describe() + ": no such camera (libcamera lists" +
                         (list.empty() ? std::string(" none") : list) + ")");
    }
  }
  try {
    if (impl_->camera->acquire() != 0)
      throw CaptureError(Describe() + ": in use by another process");
    impl_->acquired = true;
    impl_->camera->disconnected.connect(impl_.get(), &Impl::OnDisconnected);
    impl_->config = impl_->camera->generateConfiguration({lc::StreamRole::VideoRecording});
    if (!impl_->config || impl_->config->size() == 0) {
      throw CaptureError(Describe() + ": no configuration for video recording");
    }
    lc::StreamConfiguration& sc = impl_->config->at(0);
    if (controls_.pixel_format) {
      const lc::PixelFormat pf = lc::PixelFormat::fromString(*controls_.pixel_format);
      RawLayout l;
      if (!pf.isValid() || !LayoutOf(pf, &l)) {
        throw CaptureError(Describe() + ": pixel format '" + *controls_.pixel_format +
                           "' is not one the station converts");
      }
      sc.pixelFormat = pf;
    } else {
      // Prefer a format that needs no demosaicing or chroma upsampling.
      for (const lc::PixelFormat& pf :
           {lc::formats::RGB888, lc::formats::BGR888, lc::formats::XRGB8888, lc::formats::YUYV,
            lc::formats::NV12}) {
        const auto offered = sc.formats().pixelformats();
        if (std::find(offered.begin(), offered.end(), pf) != offered.end()) {
          sc.pixelFormat = pf;
          break;
        }
      }
    }
    if (controls_.width) sc.size.width = static_cast<unsigned>(*controls_.width);
    if (controls_.height) sc.size.height = static_cast<unsigned>(*controls_.height);
    sc.bufferCount = static_cast<unsigned>(options_.buffers);
    const std::string asked = sc.toString();
    switch (impl_->config->validate()) {
      case lc::CameraConfiguration::Invalid:
        throw CaptureError(Describe() + ": the configuration " + asked + " is invalid");
      case lc::CameraConfiguration::Adjusted:
        adjusted_ = true;
        break;
      case lc::CameraConfiguration::Valid:
        adjusted_ = false;
        break;
    }
    if (controls_.pixel_format && sc.pixelFormat.toString() != *controls_.pixel_format) {
      throw CaptureError(Describe() + ": asked for " + *controls_.pixel_format +
                         ", the pipeline offers " + sc.pixelFormat.toString());
    }
    if (!LayoutOf(sc.pixelFormat, &layout_)) {
      throw CaptureError(Describe() + ": the pipeline chose " + sc.pixelFormat.toString() +
                         ", which the station does not convert");
    }
    if (impl_->camera->configure(impl_->config.get()) != 0) {
      throw CaptureError(Describe() + ": configure(" + sc.toString() + ") failed");
    }
    pixel_format_ = sc.pixelFormat.toString();
    width_ = static_cast<int>(sc.size.width);
    height_ = static_cast<int>(sc.size.height);
    stride_ = sc.stride;
    impl_->stream = sc.stream();

    lc::ControlList& ctl = impl_->start_controls;
    ctl.clear();
    const lc::ControlInfoMap& info = impl_->camera->controls();
    auto need = [&](const lc::ControlId& id, const std::string& what) {
      if (info.find(&id) == info.end()) {
        throw CaptureError(Describe() + ": the camera has no " + what + " control");
      }
    };
    if (controls_.exposure_us) {
      need(lc::controls::ExposureTime, "exposure");
      if (info.find(&lc::controls::AeEnable) != info.end()) ctl.set(lc::controls::AeEnable, false);
      ctl.set(lc::controls::ExposureTime,
              static_cast<int32_t>(std::lround(*controls_.exposure_us)));
    }
    if (controls_.gain) {
      need(lc::controls::AnalogueGain, "analogue gain");
      ctl.set(lc::controls::AnalogueGain, static_cast<float>(*controls_.gain));
    }
    if (controls_.white_balance_k) {
      need(lc::controls::ColourTemperature, "colour temperature");
      if (info.find(&lc::controls::AwbEnable) != info.end())
        ctl.set(lc::controls::AwbEnable, false);
      ctl.set(lc::controls::ColourTemperature,
              static_cast<int32_t>(std::lround(*controls_.white_balance_k)));
    }
    fps_ = 0;
    if (controls_.fps) {
      need(lc::controls::FrameDurationLimits, "frame duration");
      const auto d = static_cast<int64_t>(std::llround(1e6 / *controls_.fps));
      ctl.set(lc::controls::FrameDurationLimits, lc::Span<const int64_t, 2>({d, d}));
      fps_ = *controls_.fps;
    }
    if (controls_.trigger || controls_.packet_size || controls_.offset_x || controls_.offset_y) {
      throw CaptureError(Describe() + ": trigger, packet size and ROI offsets are GigE settings");
    }
  } catch (...) {
    Close();
    throw;
  }
}

void LibcameraSource::Start() {
  Open();
  if (impl_->streaming) return;
  impl_->allocator = std::make_unique<lc::FrameBufferAllocator>(impl_->camera);
  if (impl_->allocator->allocate(impl_->stream) < 0) {
    throw CaptureError(Describe() + ": cannot allocate frame buffers");
  }
  impl_->requests.clear();
  impl_->mapped.clear();
  for (const auto& buf : impl_->allocator->buffers(impl_->stream)) {
    // The planes of a buffer share one dmabuf: map it once, whole.
    const auto& planes = buf->planes();
    size_t length = 0;
    for (const auto& p : planes)
      length = std::max(length, static_cast<size_t>(p.offset + p.length));
    void* m = mmap(nullptr, length, PROT_READ, MAP_SHARED, planes[0].fd.get(), 0);
    if (m == MAP_FAILED) throw CaptureError(Describe() + ": cannot map a frame buffer");
    impl_->mapped[buf.get()] = {static_cast<uint8_t*>(m), length};
    auto req = impl_->camera->createRequest();
    if (!req || req->addBuffer(impl_->stream, buf.get()) != 0) {
      throw CaptureError(Describe() + ": cannot create a request");
    }
    impl_->requests.push_back(std::move(req));
  }
  impl_->camera->requestCompleted.connect(impl_.get(), &Impl::OnRequestCompleted);
  if (impl_->camera->start(&impl_->start_controls) != 0) {
    throw CaptureError(Describe() + ": start failed");
  }
  impl_->streaming = true;
  for (auto& r : impl_->requests) impl_->camera->queueRequest(r.get());
  unwrap_.Reset();
  stats_ = {};
}

void LibcameraSource::Stop() {
  if (!impl_->streaming) return;
  impl_->streaming = false;
  impl_->camera->stop();
  impl_->camera->requestCompleted.disconnect(impl_.get(), &Impl::OnRequestCompleted);
  {
    std::lock_guard lock(impl_->mutex);
    impl_->done.clear();
  }
  impl_->requests.clear();
  for (auto& [buf, m] : impl_->mapped) munmap(m.first, m.second);
  impl_->mapped.clear();
  if (impl_->allocator) impl_->allocator->free(impl_->stream);
  impl_->allocator.reset();
}

void LibcameraSource::Close() {
  Stop();
  if (impl_->camera) {
    impl_->camera->disconnected.disconnect(impl_.get(), &Impl::OnDisconnected);
    if (impl_->acquired) impl_->camera->release();
    impl_->acquired = false;
  }
  impl_->config.reset();
  impl_->stream = nullptr;
  impl_->camera.reset();
  impl_->manager.reset();  // the last user stops the manager
}

bool LibcameraSource::Read(Frame& frame) {
  if (!impl_->streaming) throw CaptureError(Describe() + ": Read() before Start()");
  while (true) {
    if (disconnected()) return false;
    lc::Request* r = nullptr;
    {
      std::unique_lock lock(impl_->mutex);
      impl_->done_cv.wait_for(lock, std::chrono::milliseconds(options_.poll_ms),
                              [&] { return !impl_->done.empty() || disconnected(); });
      if (impl_->done.empty()) continue;
      r = impl_->done.front();
      impl_->done.pop_front();
    }
    if (r->status() == lc::Request::RequestCancelled) continue;
    lc::FrameBuffer* buf = r->findBuffer(impl_->stream);
    const lc::FrameMetadata& md = buf->metadata();
    int64_t gap = 0;
    const int64_t seq = unwrap_.Next(md.sequence, &gap);
    bool ok = md.status == lc::FrameMetadata::FrameSuccess;
    if (ok) {
      const auto& m = impl_->mapped.at(buf);
      const size_t offset = buf->planes()[0].offset;
      size_t used = 0;
      for (const auto& p : md.planes()) used += p.bytesused;
      // Planes laid out one after the other in the dmabuf: read them as one buffer.
      const size_t avail = m.second - offset;
      try {
        frame.image = ConvertToStation(m.first + offset, std::min(avail, std::max(used, avail)),
                                       width_, height_, layout_ == RawLayout::kMjpeg ? 0 : stride_,
                                       layout_, Describe() + ", frame " + std::to_string(seq));
      } catch (...) {
        r->reuse(lc::Request::ReuseBuffers);
        impl_->camera->queueRequest(r);
        throw;
      }
      frame.sequence = seq;
      frame.timestamp_ns = static_cast<int64_t>(md.timestamp);
      frame.format = StationFormatOf(layout_);
    } else {
      ++stats_.frames_incomplete;
    }
    r->reuse(lc::Request::ReuseBuffers);
    impl_->camera->queueRequest(r);
    if (!ok) continue;
    stats_.camera_sequence_gaps += gap;
    ++stats_.frames_delivered;
    return true;
  }
}

}  // namespace artiface::capture
