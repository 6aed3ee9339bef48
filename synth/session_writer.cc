#include "synth/session_writer.h"

#include <chrono>
#include <sstream>

#include <nlohmann/json.hpp>

#include "capture/recording.h"
#include "synth/ground_truth.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::synth {

Occlusion ParseOcclusion(const std::string& text) {
  std::vector<std::string> f;
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, ':')) f.push_back(part);
  const std::string usage =
      "occlusion '" + text + "': expected MARKER:FIRST:LAST[:front|profile] or MARKER:lost:FRAME";
  Occlusion o;
  try {
    if (f.size() == 3 && f[1] == "lost") {
      o.marker = f[0];
      o.lost = true;
      o.first_frame = std::stoll(f[2]);
      return o;
    }
    if (f.size() == 3 || f.size() == 4) {
      o.marker = f[0];
      o.first_frame = std::stoll(f[1]);
      o.last_frame = std::stoll(f[2]);
      if (f.size() == 4) {
        if (f[3] == "front") {
          o.view = calib::View::kFront;
        } else if (f[3] == "profile") {
          o.view = calib::View::kProfile;
        } else {
          throw InputError(usage);
        }
      }
      if (o.last_frame < o.first_frame) throw InputError(usage + " (LAST < FIRST)");
      return o;
    }
  } catch (const std::logic_error&) {
    throw InputError(usage);
  }
  throw InputError(usage);
}

SessionSummary WriteSyntheticSession(const SessionSpec& spec) {
  const auto& dir = spec.out_dir;
  if (spec.width_px < 64 || spec.height_px < 36) {
    throw InputError("--width/--height: the image must be at least 64x36, got " +
                     std::to_string(spec.width_px) + "x" + std::to_string(spec.height_px));
  }
  if (spec.fps <= 0) throw InputError("--fps must be positive");
  std::vector<std::string> items = spec.items;
  if (items.empty()) {
    for (const CorpusItem& it : ReferenceCorpus()) items.push_back(it.id);
  }
  for (const auto& id : items) FindCorpusItem(id);  // validates every id up front
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string() + ": cannot create the folder (" + ec.message() + ")");
  const auto video = dir / "session.afv";
  for (const auto& name : {"session.afv", "session.afv.frames.csv", "rig.json", "beads.json",
                           "session.json", "truth_points.csv", "truth_frames.csv"}) {
    if (std::filesystem::exists(dir / name)) {
      throw InputError((dir / name).string() + ": exists already; a session is never overwritten");
    }
  }
  calib::MirrorRig rig = DefaultRig(spec.width_px, spec.height_px);
  if (!spec.lens_distortion) {
    rig.camera.k1 = rig.camera.k2 = rig.camera.p1 = rig.camera.p2 = rig.camera.k3 = 0;
  }
  SceneOptions scene = spec.scene;
  scene.seed = spec.seed;
  const SceneRenderer renderer(rig, spec.layout, scene);
  const auto session = GenerateSession(items, spec.frames_per_item, spec.seed);

  WriteFileAtomically(dir / "rig.json", RigToJson(rig));
  WriteFileAtomically(dir / "beads.json", BeadLayoutToJson(spec.layout));
  nlohmann::json meta;
  meta["format"] = "artiface-synthetic-session";
  meta["version"] = 1;
  meta["seed"] = spec.seed;
  meta["items"] = items;
  meta["frames_per_item"] = spec.frames_per_item;
  meta["fps"] = spec.fps;
  meta["codec"] = capture::CodecName(spec.codec);
  meta["video"] = "session.afv";
  meta["noise_sigma_grey"] = scene.effects.noise_sigma_grey;
  meta["blur_sigma_px"] = scene.effects.blur_sigma_px;
  meta["lighting_drift_amplitude"] = scene.effects.lighting_drift_amplitude;
  meta["head_motion_mm"] = scene.head_motion_mm;
  meta["head_motion_deg"] = scene.head_motion_deg;
  nlohmann::json occ = nlohmann::json::array();
  for (const Occlusion& o : scene.occlusions) {
    occ.push_back({{"marker", o.marker},
                   {"first_frame", o.first_frame},
                   {"last_frame", o.last_frame},
                   {"lost", o.lost},
                   {"view", o.view ? calib::ViewName(*o.view) : "both"}});
  }
  meta["occlusions"] = occ;
  nlohmann::json spread;
  const auto sd = ParameterStdDevs();
  for (int k = 0; k < ArticulationParams::kCount; ++k)
    spread[ArticulationParams::Names()[k]] = sd[k];
  meta["parameter_std_over_corpus"] = spread;
  WriteFileAtomically(dir / "session.json", meta.dump(2) + "\n");

  const auto t0 = std::chrono::steady_clock::now();
  capture::RecorderOptions ro;
  ro.codec = spec.codec;
  ro.nominal_fps = spec.fps;
  capture::Recorder recorder(video, rig.camera.width_px, rig.camera.height_px,
                             capture::PixelFormat::kBgr24, ro);
  TruthWriter truth(dir);
  capture::Frame frame;
  frame.format = capture::PixelFormat::kBgr24;
  const auto total = static_cast<int64_t>(session.size());
  for (int64_t f = 0; f < total; ++f) {
    const FrameTruth t = renderer.Render(f, session[static_cast<size_t>(f)], frame.image);
    frame.sequence = f;
    frame.timestamp_ns = static_cast<int64_t>(static_cast<double>(f) * 1e9 / spec.fps);
    recorder.Write(frame);
    truth.Append(t);
    if (spec.progress) spec.progress(f + 1, total);
  }
  recorder.Close();
  SessionSummary s;
  s.frames = total;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.video = video;
  return s;
}

}  // namespace artiface::synth
