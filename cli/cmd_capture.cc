// `artiface capture info|frame|record-synthetic`: inspect recordings and video files, export
// a frame, and record the synthetic camera live (exercising the live recorder).
#include <cstdio>
#include <memory>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "capture/async_recorder.h"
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
    if (std::filesystem::exists(log_path)) {
      int64_t dropped = 0;
      const auto log = capture::ReadFrameLog(log_path);
      for (const auto& row : log) dropped += row.dropped_before;
      std::printf("  frame log: %zu frames, %lld dropped by the camera\n", log.size(),
                  static_cast<long long>(dropped));
    }
  } else if (auto* v = dynamic_cast<capture::VideoFileSource*>(src.get())) {
    std::printf("  codec %s%s\n  %s\n", v->codec_name().c_str(),
                v->intra_only() ? " (every frame a keyframe)" : "", v->end_message().c_str());
  }
}

}  // namespace

void RegisterCaptureCommands(CLI::App& app) {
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
