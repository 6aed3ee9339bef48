#include "capture/gige_source.h"

#include <chrono>
#include <cmath>

#include <arv.h>

namespace artiface::capture {

namespace {

std::string TakeMessage(GError* e) {
  std::string m = e && e->message ? e->message : "unknown Aravis error";
  if (e) g_error_free(e);
  return m;
}

bool LayoutOf(ArvPixelFormat f, RawLayout* layout) {
  switch (f) {
    case ARV_PIXEL_FORMAT_MONO_8:
      *layout = RawLayout::kGray8;
      return true;
    case ARV_PIXEL_FORMAT_MONO_16:
      *layout = RawLayout::kGray16Le;
      return true;
    case ARV_PIXEL_FORMAT_RGB_8_PACKED:
      *layout = RawLayout::kRgb24;
      return true;
    case ARV_PIXEL_FORMAT_BGR_8_PACKED:
      *layout = RawLayout::kBgr24;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_RG_8:
      *layout = RawLayout::kBayerRggb8;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_BG_8:
      *layout = RawLayout::kBayerBggr8;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_GR_8:
      *layout = RawLayout::kBayerGrbg8;
      return true;
    case ARV_PIXEL_FORMAT_BAYER_GB_8:
      *layout = RawLayout::kBayerGbrg8;
      return true;
    case ARV_PIXEL_FORMAT_YUV_422_YUYV_PACKED:
      *layout = RawLayout::kYuyv;
      return true;
    case ARV_PIXEL_FORMAT_YUV_422_PACKED:
      *layout = RawLayout::kUyvy;
      return true;
    default:
      return false;
  }
}

int64_t MonotonicMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

struct GigeSource::Impl {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  gulong lost_handler = 0;
  std::atomic<bool> control_lost{false};
  int64_t last_frame_ms = 0;
  bool streaming = false;

  static void OnControlLost(ArvDevice* /*device*/, gpointer self) {
    static_cast<Impl*>(self)->control_lost.store(true);
  }
};

std::vector<DeviceInfo> ListGigeCameras() {
  arv_update_device_list();
  std::vector<DeviceInfo> out;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    const char* protocol = arv_get_device_protocol(i);
    if (!protocol || std::string(protocol) != "GigEVision") continue;
    DeviceInfo d;
    const char* address = arv_get_device_address(i);
    const char* id = arv_get_device_id(i);
    d.spec = std::string("gige:") + (address ? address : (id ? id : ""));
    d.backend = "gige";
    d.name = std::string(arv_get_device_vendor(i) ? arv_get_device_vendor(i) : "") + " " +
             (arv_get_device_model(i) ? arv_get_device_model(i) : "");
    d.details = std::string("id ") + (id ? id : "?") + ", serial " +
                (arv_get_device_serial_nbr(i) ? arv_get_device_serial_nbr(i) : "?");
    out.push_back(std::move(d));
  }
  return out;
}

GigeSource::GigeSource(std::string address, CameraControls controls, GigeSourceOptions options)
    : address_(std::move(address)),
      controls_(std::move(controls)),
      options_(options),
      impl_(std::make_unique<Impl>()) {}

GigeSource::~GigeSource() { Close(); }

std::string GigeSource::Describe() const {
  return "GigE camera " + (model_.empty() ? std::string() : "'" + model_ + "' ") + "at " + address_;
}

void GigeSource::Check(void* gerror, const std::string& what) {
  if (!gerror) return;
  throw CaptureError(Describe() + ": " + what + ": " + TakeMessage(static_cast<GError*>(gerror)));
}

void GigeSource::Open() {
  if (impl_->camera) return;
  ClearDisconnected();
  GError* e = nullptr;
  ArvCamera* cam = arv_camera_new(address_.c_str(), &e);
  if (!cam || e) {
    if (cam) g_object_unref(cam);
    throw CaptureError(Describe() + ": cannot open: " + TakeMessage(e));
  }
  if (!arv_camera_is_gv_device(cam)) {
    g_object_unref(cam);
    throw CaptureError(Describe() + ": not a GigE Vision device");
  }
  impl_->camera = cam;
  impl_->control_lost.store(false);
  const char* vendor = arv_camera_get_vendor_name(cam, nullptr);
  const char* model = arv_camera_get_model_name(cam, nullptr);
  model_ = std::string(vendor ? vendor : "") + (vendor && model ? " " : "") + (model ? model : "");
  impl_->lost_handler = g_signal_connect_data(arv_camera_get_device(cam), "control-lost",
                                              reinterpret_cast<GCallback>(&Impl::OnControlLost),
                                              impl_.get(), nullptr, static_cast<GConnectFlags>(0));
  try {
    ApplyControls();
  } catch (...) {
    Close();
    throw;
  }
}

void GigeSource::ApplyControls() {
  ArvCamera* cam = impl_->camera;
  GError* e = nullptr;
  if (controls_.pixel_format) {
    arv_camera_set_pixel_format_from_string(cam, controls_.pixel_format->c_str(), &e);
    Check(e, "pixel format '" + *controls_.pixel_format + "'");
  }
  if (controls_.width || controls_.height || controls_.offset_x || controls_.offset_y) {
    gint x = 0, y = 0, w = 0, h = 0;
    arv_camera_get_region(cam, &x, &y, &w, &h, &e);
    Check(e, "reading the region");
    gint wmin = 0, wmax = 0, hmin = 0, hmax = 0;
    arv_camera_get_width_bounds(cam, &wmin, &wmax, &e);
    Check(e, "reading the width range");
    arv_camera_get_height_bounds(cam, &hmin, &hmax, &e);
    Check(e, "reading the height range");
    const int ww = controls_.width.value_or(w) + controls_.offset_x.value_or(0);
    const int hh = controls_.height.value_or(h) + controls_.offset_y.value_or(0);
    if (controls_.width.value_or(w) < wmin || ww > wmax || controls_.height.value_or(h) < hmin ||
        hh > hmax) {
      throw CaptureError(Describe() + ": region " + std::to_string(controls_.width.value_or(w)) +
                         "x" + std::to_string(controls_.height.value_or(h)) + " at " +
                         std::to_string(controls_.offset_x.value_or(0)) + "," +
                         std::to_string(controls_.offset_y.value_or(0)) +
                         " does not fit the sensor (width " + std::to_string(wmin) + ".." +
                         std::to_string(wmax) + ", height " + std::to_string(hmin) + ".." +
                         std::to_string(hmax) + ")");
    }
    // Offsets first to 0 so that a larger size fits, then size, then the offsets asked for.
    arv_camera_set_region(cam, 0, 0, controls_.width.value_or(w), controls_.height.value_or(h), &e);
    Check(e, "region size " + std::to_string(controls_.width.value_or(w)) + "x" +
                 std::to_string(controls_.height.value_or(h)));
    if (controls_.offset_x || controls_.offset_y) {
      arv_camera_set_region(cam, controls_.offset_x.value_or(0), controls_.offset_y.value_or(0),
                            controls_.width.value_or(w), controls_.height.value_or(h), &e);
      Check(e, "region offset");
    }
    gint rx = 0, ry = 0, rw = 0, rh = 0;
    arv_camera_get_region(cam, &rx, &ry, &rw, &rh, &e);
    Check(e, "reading the region");
    if ((controls_.width && rw != *controls_.width) ||
        (controls_.height && rh != *controls_.height)) {
      throw CaptureError(Describe() + ": asked for a " +
                         std::to_string(controls_.width.value_or(w)) + "x" +
                         std::to_string(controls_.height.value_or(h)) + " region, the camera set " +
                         std::to_string(rw) + "x" + std::to_string(rh));
    }
  }
  if (controls_.trigger) {
    const std::string& t = *controls_.trigger;
    if (t == "off") {
      arv_camera_clear_triggers(cam, &e);
      free_running_ = true;
    } else {
      arv_camera_set_trigger(cam, t == "software" ? "Software" : t.c_str(), &e);
      free_running_ = false;
    }
    Check(e, "trigger '" + t + "'");
  }
  if (controls_.fps) {
    arv_camera_set_frame_rate(cam, *controls_.fps, &e);
    Check(e, "frame rate " + std::to_string(*controls_.fps));
  }
  if (controls_.exposure_us) {
    if (arv_camera_is_exposure_auto_available(cam, nullptr)) {
      arv_camera_set_exposure_time_auto(cam, ARV_AUTO_OFF, nullptr);
    }
    arv_camera_set_exposure_time(cam, *controls_.exposure_us, &e);
    Check(e, "exposure " + std::to_string(*controls_.exposure_us) + " us");
  }
  if (controls_.gain) {
    if (arv_camera_is_gain_auto_available(cam, nullptr)) {
      arv_camera_set_gain_auto(cam, ARV_AUTO_OFF, nullptr);
    }
    arv_camera_set_gain(cam, *controls_.gain, &e);
    Check(e, "gain " + std::to_string(*controls_.gain));
  }
  if (controls_.white_balance_k) {
    throw CaptureError(Describe() +
                       ": white balance by colour temperature is not a GenICam "
                       "feature; set BalanceRatio on the camera");
  }
  if (!controls_.packet_size || *controls_.packet_size == 0) {
    packet_size_ = static_cast<int>(arv_camera_gv_auto_packet_size(cam, &e));
    Check(e, "negotiating the packet size");
  } else {
    arv_camera_gv_set_packet_size(cam, *controls_.packet_size, &e);
    Check(e, "packet size " + std::to_string(*controls_.packet_size));
    packet_size_ = static_cast<int>(arv_camera_gv_get_packet_size(cam, &e));
    Check(e, "reading the packet size");
  }
  gint x = 0, y = 0;
  arv_camera_get_region(cam, &x, &y, &width_, &height_, &e);
  Check(e, "reading the region");
  const ArvPixelFormat pf = arv_camera_get_pixel_format(cam, &e);
  Check(e, "reading the pixel format");
  const char* pf_name = arv_camera_get_pixel_format_as_string(cam, nullptr);
  pixel_format_ = pf_name ? pf_name : "?";
  if (!LayoutOf(pf, &layout_)) {
    throw CaptureError(Describe() + ": pixel format '" + pixel_format_ +
                       "' is not one the station converts (Mono8, Mono16, RGB8, BGR8, "
                       "Bayer*8, YUV422)");
  }
  fps_ = arv_camera_is_frame_rate_available(cam, nullptr) ? arv_camera_get_frame_rate(cam, nullptr)
                                                          : 0.0;
}

void GigeSource::Start() {
  Open();
  if (impl_->streaming) return;
  GError* e = nullptr;
  ArvStream* stream = arv_camera_create_stream(impl_->camera, nullptr, nullptr, &e);
  if (!stream || e) {
    if (stream) g_object_unref(stream);
    throw CaptureError(Describe() + ": cannot create the stream: " + TakeMessage(e));
  }
  impl_->stream = stream;
  if (ARV_IS_GV_STREAM(stream)) {
    // Let Aravis size the socket buffer to a frame: at 1280x720 RGB the default drops packets.
    g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, nullptr);
  }
  const guint payload = arv_camera_get_payload(impl_->camera, &e);
  Check(e, "reading the payload size");
  for (int i = 0; i < options_.stream_buffers; ++i) {
    arv_stream_push_buffer(stream, arv_buffer_new_allocate(payload));
  }
  arv_camera_start_acquisition(impl_->camera, &e);
  Check(e, "starting the acquisition");
  impl_->streaming = true;
  impl_->last_frame_ms = MonotonicMs();
  unwrap_.Reset();
  stats_ = {};
}

void GigeSource::Stop() {
  if (!impl_->streaming) return;
  impl_->streaming = false;
  if (impl_->camera && !disconnected()) arv_camera_stop_acquisition(impl_->camera, nullptr);
  if (impl_->stream) {
    guint64 completed = 0, failures = 0, underruns = 0;
    arv_stream_get_statistics(impl_->stream, &completed, &failures, &underruns);
    stats_.frames_lost_by_station = static_cast<int64_t>(underruns);
    g_object_unref(impl_->stream);
    impl_->stream = nullptr;
  }
}

void GigeSource::Close() {
  Stop();
  if (impl_->camera) {
    if (impl_->lost_handler) {
      g_signal_handler_disconnect(arv_camera_get_device(impl_->camera), impl_->lost_handler);
      impl_->lost_handler = 0;
    }
    g_object_unref(impl_->camera);
    impl_->camera = nullptr;
  }
}

LiveStats GigeSource::stats() const {
  LiveStats s = stats_;
  if (impl_->stream) {
    guint64 completed = 0, failures = 0, underruns = 0;
    arv_stream_get_statistics(impl_->stream, &completed, &failures, &underruns);
    s.frames_lost_by_station = static_cast<int64_t>(underruns);
  }
  return s;
}

void GigeSource::SoftwareTrigger() {
  if (!impl_->camera) throw CaptureError(Describe() + ": not open");
  GError* e = nullptr;
  arv_camera_software_trigger(impl_->camera, &e);
  Check(e, "software trigger");
}

bool GigeSource::Read(Frame& frame) {
  if (!impl_->streaming) throw CaptureError(Describe() + ": Read() before Start()");
  while (true) {
    if (disconnected()) return false;
    if (impl_->control_lost.load()) {
      MarkDisconnected("the camera stopped answering (GigE Vision control channel lost)");
      return false;
    }
    ArvBuffer* b =
        arv_stream_timeout_pop_buffer(impl_->stream, static_cast<guint64>(options_.poll_ms) * 1000);
    if (!b) {
      if (free_running_ && MonotonicMs() - impl_->last_frame_ms > options_.stall_ms) {
        // No frame for a long time: ask the camera something it must answer.
        guint32 value = 0;
        GError* e = nullptr;
        // 0x0A00: the GigE Vision Control Channel Privilege register (bootstrap).
        arv_device_read_register(arv_camera_get_device(impl_->camera), 0x0A00, &value, &e);
        if (e) {
          MarkDisconnected("no frame for " + std::to_string(options_.stall_ms) +
                           " ms and the camera does not answer: " + TakeMessage(e));
          return false;
        }
        impl_->last_frame_ms = MonotonicMs();
      }
      continue;
    }
    const ArvBufferStatus status = arv_buffer_get_status(b);
    if (status != ARV_BUFFER_STATUS_SUCCESS ||
        arv_buffer_get_payload_type(b) != ARV_BUFFER_PAYLOAD_TYPE_IMAGE) {
      // Missing packets, a timeout or a size mismatch: the frame is not whole. Counted; its
      // frame id still advances the sequence, so the gap shows in the recording too.
      ++stats_.frames_incomplete;
      arv_stream_push_buffer(impl_->stream, b);
      continue;
    }
    impl_->last_frame_ms = MonotonicMs();
    const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
    RawLayout layout = layout_;
    if (!LayoutOf(arv_buffer_get_image_pixel_format(b), &layout)) layout = layout_;
    size_t size = 0;
    const auto* data = static_cast<const uint8_t*>(arv_buffer_get_image_data(b, &size));
    int64_t gap = 0;
    const int64_t seq = unwrap_.Next(static_cast<int64_t>(arv_buffer_get_frame_id(b)), &gap);
    const std::string context = Describe() + ", frame " + std::to_string(seq);
    try {
      frame.image = ConvertToStation(data, size, w, h, 0, layout, context);
    } catch (...) {
      arv_stream_push_buffer(impl_->stream, b);
      throw;
    }
    const guint64 ts = arv_buffer_get_timestamp(b);
    last_system_ns_ = static_cast<int64_t>(arv_buffer_get_system_timestamp(b));
    frame.timestamp_ns = ts ? static_cast<int64_t>(ts) : last_system_ns_;
    frame.sequence = seq;
    frame.format = StationFormatOf(layout);
    arv_stream_push_buffer(impl_->stream, b);
    stats_.camera_sequence_gaps += gap;
    ++stats_.frames_delivered;
    return true;
  }
}

}  // namespace artiface::capture
