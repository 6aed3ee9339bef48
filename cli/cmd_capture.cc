// `artiface capture info|frame|record-synthetic`: inspect recordings and video files, export
// a frame, and record the synthetic camera live (exercising the live recorder).
// `artiface devices` lists the cameras of every backend; `artiface record --source SPEC`
// records a take from any of them while counting what was lost and by whom.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "capture/async_recorder.h"
#include "capture/capture_loop.h"
#include "capture/devices.h"
#include "capture/recording.h"
#include "capture/video_file_source.h"
#include "cli/commands.h"
#include "synth/live_source.h"
#include "util/error.h"

namespace artiface::cli {
namespace {

std::unique_ptr<capture::SeekableFrameSource> OpenAny(const std::string& path) {
  if (path.ends_with(".afv")) {
    auto r = std::make_unique<capture::RecordingReader>(path);
    r->Open();
    return r;
  }
  auto v = std::make_unique<capture::VideoFileSource>(path);
  v->Open();
  return v;
}

void Info(const std::string& path) {
  auto src = OpenAny(path);
  std::printf("%s\n  %d x %d %s, %.3f frames/s nominal, %lld readable frames\n",
              src->Describe().c_str(), src->width(), src->height(),
              capture::PixelFormatName(src->format()), src->nominal_fps(),
              static_cast<long long>(src->FrameCount()));
  if (auto* r = dynamic_cast<capture::RecordingReader*>(src.get())) {
    std::printf("  codec %s\n  %s\n", capture::CodecName(r->codec()), r->end_message().c_str());
    const auto log_path = capture::Recorder::FrameLogPath(path);
    const auto events_path = capture::TakeEventsPath(path);
    if (std::filesystem::exists(events_path)) {
      for (const auto& e : capture::ReadTakeEvents(events_path)) {
        if (e.kind == "camera_gap" || e.kind == "station_drop" || e.kind == "timestamp_gap")
          continue;
        std::printf("  event %s (after %lld frames): %s\n", e.kind.c_str(),
                    static_cast<long long>(e.frame_index), e.detail.c_str());
      }
    }
    if (std::filesystem::exists(log_path)) {
      int64_t dropped = 0;
      const auto log = capture::ReadFrameLog(log_path);
      for (const auto& row : log) dropped += row.dropped_before;
      std::printf("  frame log: %zu frames, %lld missing in the sequence numbers\n", log.size(),
                  static_cast<long long>(dropped));
    }
  } else if (auto* v = dynamic_cast<capture::VideoFileSource*>(src.get())) {
    std::printf("  codec %s%s\n  %s\n", v->codec_name().c_str(),
                v->intra_only() ? " (every frame a keyframe)" : "", v->end_message().c_str());
  }
}

std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted.store(true); }

struct LiveRecordArgs {
  std::string source, out, codec = "huffyuv", pixel_format, trigger;
  int64_t frames = 0;
  double seconds = 0;
  int width = 0, height = 0, offset_x = -1, offset_y = -1, queue = 64, packet_size = -1;
  double fps = 0, exposure_us = 0, gain = -1, white_balance_k = 0;
};

void LiveRecord(const LiveRecordArgs& a) {
  capture::CameraControls c;
  if (a.width > 0) c.width = a.width;
  if (a.height > 0) c.height = a.height;
  if (a.offset_x >= 0) c.offset_x = a.offset_x;
  if (a.offset_y >= 0) c.offset_y = a.offset_y;
  if (a.fps > 0) c.fps = a.fps;
  if (a.exposure_us > 0) c.exposure_us = a.exposure_us;
  if (a.gain >= 0) c.gain = a.gain;
  if (a.white_balance_k > 0) c.white_balance_k = a.white_balance_k;
  if (!a.pixel_format.empty()) c.pixel_format = a.pixel_format;
  if (!a.trigger.empty()) c.trigger = a.trigger;
  if (a.packet_size >= 0) c.packet_size = a.packet_size;
  if (std::filesystem::exists(a.out))
    throw InputError(a.out + ": exists already (never overwritten)");
  auto source = capture::OpenSource(a.source, c);
  capture::CaptureLoopOptions lo;
  lo.recorder.recorder.codec = capture::ParseCodec(a.codec, "--codec");
  lo.recorder.queue_frames = a.queue;
  lo.max_frames = a.frames;
  lo.max_seconds = a.seconds;
  capture::CaptureLoop loop(*source, a.out, lo);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::printf("recording %s: %d x %d %s, %.3f frames/s -> %s\n", source->Describe().c_str(),
              source->width(), source->height(), capture::PixelFormatName(source->format()),
              source->nominal_fps(), a.out.c_str());
  std::fflush(stdout);
  loop.Start();
  while (loop.running()) {
    if (g_interrupted.load()) loop.RequestStop();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const capture::CaptureReport r = loop.Wait();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::printf(
      "%lld frames read, %lld recorded in %.2f s; dropped by the station: %lld; "
      "missing in the camera's sequence: %lld (incomplete frames discarded: %lld)\n",
      static_cast<long long>(r.frames_read), static_cast<long long>(r.frames_recorded), r.seconds,
      static_cast<long long>(r.dropped_by_station), static_cast<long long>(r.camera_gaps),
      static_cast<long long>(r.camera.frames_incomplete));
  if (r.disconnected) std::printf("the camera went away: %s\n", r.disconnect_reason.c_str());
  if (!r.error.empty()) throw capture::CaptureError(r.error);
}

}  // namespace

void RegisterCaptureCommands(CLI::App& app) {
  synth::RegisterSyntheticSourceScheme();
  CLI::App* dev = app.add_subcommand("devices", "List the cameras of every capture backend");
  auto specs_only = std::make_shared<bool>(false);
  dev->add_flag("--specs", *specs_only, "Print only the specs, one per line (for scripts)");
  dev->callback([specs_only] {
    const capture::DeviceListing l = capture::ListDevices();
    if (*specs_only) {
      for (const auto& d : l.devices) std::printf("%s\n", d.spec.c_str());
      return;
    }
    for (const auto& d : l.devices) {
      std::printf("%-28s %s\n    %s\n", d.spec.c_str(), d.name.c_str(), d.details.c_str());
    }
    if (l.devices.empty()) std::printf("no camera found\n");
    for (const auto& n : l.notes) std::printf("note: %s\n", n.c_str());
  });

  auto la = std::make_shared<LiveRecordArgs>();
  CLI::App* live = app.add_subcommand(
      "record",
      "Record a take from a camera (or a file, or the synthetic scene), losslessly, "
      "counting the frames lost by the camera and by the station");
  live->add_option("--source", la->source,
                   "v4l2:/dev/videoN | libcamera:ID | gige:ADDRESS | file:PATH | synthetic "
                   "(see `artiface devices`)")
      ->required();
  live->add_option("--out", la->out, "Output take (.afv; never overwritten)")->required();
  live->add_option("--frames", la->frames, "Stop after this many frames (0: no limit)")
      ->check(CLI::Range(int64_t{0}, int64_t{100000000}));
  live->add_option("--seconds", la->seconds, "Stop after this long (0: no limit; Ctrl-C stops)")
      ->check(CLI::Range(0.0, 1e6));
  live->add_option("--width", la->width, "Image width (GigE: ROI width)")
      ->check(CLI::Range(1, 16384));
  live->add_option("--height", la->height, "Image height")->check(CLI::Range(1, 16384));
  live->add_option("--offset-x", la->offset_x, "GigE ROI offset")->check(CLI::Range(0, 16384));
  live->add_option("--offset-y", la->offset_y, "GigE ROI offset")->check(CLI::Range(0, 16384));
  live->add_option("--fps", la->fps, "Frame rate")->check(CLI::PositiveNumber);
  live->add_option("--pixel-format", la->pixel_format,
                   "The camera's format name: GigE Mono8/RGB8/BayerRG8, V4L2 YUYV/MJPG/GREY, "
                   "libcamera BGR888/YUYV");
  live->add_option("--exposure-us", la->exposure_us, "Exposure time (turns auto exposure off)")
      ->check(CLI::PositiveNumber);
  live->add_option("--gain", la->gain, "Gain (GigE dB; V4L2 device units; libcamera analogue)")
      ->check(CLI::Range(0.0, 1e6));
  live->add_option("--white-balance-k", la->white_balance_k, "Colour temperature (V4L2, libcamera)")
      ->check(CLI::Range(1000.0, 20000.0));
  live->add_option("--trigger", la->trigger, "GigE: off | software | Line1 ...");
  live->add_option("--packet-size", la->packet_size, "GigE packet size (0: negotiate)")
      ->check(CLI::Range(0, 65536));
  live->add_option("--codec", la->codec)->check(CLI::IsMember({"huffyuv", "ffv1", "raw"}));
  live->add_option("--queue", la->queue, "Recorder queue (frames); a full queue drops and counts")
      ->check(CLI::Range(1, 4096));
  live->callback([la] {
    if (la->frames == 0 && la->seconds == 0 && la->source.rfind("file:", 0) != 0) {
      std::printf("recording until Ctrl-C\n");
    }
    LiveRecord(*la);
  });

  CLI::App* cap =
      app.add_subcommand("capture", "Recordings and video files: inspect, export, record");
  cap->require_subcommand(1);

  auto info_path = std::make_shared<std::string>();
  CLI::App* info =
      cap->add_subcommand("info", "Frame count, format, codec, where the file ends, drops");
  info->add_option("file", *info_path, "Recording (.afv) or any video file FFmpeg reads")
      ->required();
  info->callback([info_path] { Info(*info_path); });

  struct FrameArgs {
    std::string file, out;
    int64_t index = 0;
  };
  auto fa = std::make_shared<FrameArgs>();
  CLI::App* frame = cap->add_subcommand("frame", "Export one frame (frame-exact) as an image");
  frame->add_option("file", fa->file, "Recording or video file")->required();
  frame->add_option("--index", fa->index, "Frame index (0-based)")->required();
  frame->add_option("--out", fa->out, "Output image (.png)")->required();
  frame->callback([fa] {
    auto src = OpenAny(fa->file);
    const capture::Frame f = src->ReadAt(fa->index);
    if (std::filesystem::exists(fa->out)) throw InputError(fa->out + ": exists already");
    if (!cv::imwrite(fa->out, f.image)) throw InputError(fa->out + ": cannot write the image");
    std::printf("frame %lld (sequence %lld, t = %.6f s) -> %s\n", static_cast<long long>(fa->index),
                static_cast<long long>(f.sequence), static_cast<double>(f.timestamp_ns) * 1e-9,
                fa->out.c_str());
  });

  struct RecordArgs {
    std::string out, codec = "huffyuv";
    int frames = 120, width = 1280, height = 720, queue = 16;
    double fps = 60;
    bool real_time = false;
  };
  auto ra = std::make_shared<RecordArgs>();
  CLI::App* rec = cap->add_subcommand(
      "record-synthetic", "Record the synthetic camera through the live recorder and report drops");
  rec->add_option("--out", ra->out, "Output recording (.afv; never overwritten)")->required();
  rec->add_option("--frames", ra->frames, "Frames to capture")->check(CLI::Range(1, 1000000));
  rec->add_option("--width", ra->width)->check(CLI::Range(64, 8192));
  rec->add_option("--height", ra->height)->check(CLI::Range(36, 8192));
  rec->add_option("--fps", ra->fps)->check(CLI::PositiveNumber);
  rec->add_option("--codec", ra->codec)->check(CLI::IsMember({"huffyuv", "ffv1", "raw"}));
  rec->add_option("--queue", ra->queue, "Recorder queue (frames)")->check(CLI::Range(1, 1024));
  rec->add_flag("--real-time", ra->real_time,
                "Pace the camera at --fps (drops if the recorder lags)");
  rec->callback([ra] {
    synth::SceneOptions so;
    auto renderer = std::make_shared<const synth::SceneRenderer>(
        synth::DefaultRig(ra->width, ra->height), synth::DefaultBeadLayout(), so);
    std::vector<std::string> items;
    for (const auto& it : synth::ReferenceCorpus()) items.push_back(it.id);
    auto session = synth::GenerateSession(items, std::max(3, ra->frames / 34 + 1), 1);
    session.resize(static_cast<size_t>(ra->frames));
    synth::LiveSourceOptions lo;
    lo.fps = ra->fps;
    lo.real_time = ra->real_time;
    synth::SyntheticCameraSource camera(renderer, session, lo);
    capture::AsyncRecorderOptions ao;
    ao.recorder.codec = capture::ParseCodec(ra->codec, "--codec");
    ao.recorder.nominal_fps = ra->fps;
    ao.queue_frames = ra->queue;
    capture::AsyncRecorder recorder(ra->out, camera.width(), camera.height(), camera.format(), ao);
    camera.Start();
    capture::Frame f;
    while (camera.Read(f)) recorder.Write(f);
    camera.Stop();
    recorder.Close();
    std::printf("%lld frames written, %lld dropped by the recorder -> %s\n",
                static_cast<long long>(recorder.frames_written()),
                static_cast<long long>(recorder.frames_dropped_by_recorder()), ra->out.c_str());
  });
}

}  // namespace artiface::cli
