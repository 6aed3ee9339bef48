// `artiface synth session`, `artiface synth layout` and `artiface synth corpus`: the
// synthetic station of issue 3 (the calibration sequence, `artiface synth calibration`, is
// registered by the calibration side under the same `synth` command).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "capture/lossless_codec.h"
#include "cli/commands.h"
#include "synth/articulation.h"
#include "synth/session_writer.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {
namespace {

CLI::App* SynthCommand(CLI::App& app) {
  try {
    return app.get_subcommand("synth");
  } catch (const CLI::OptionNotFound&) {
    CLI::App* synth = app.add_subcommand(
        "synth",
        "Synthetic station: a mirrored-face scene and calibration object with ground truth");
    synth->require_subcommand(1);
    return synth;
  }
}

struct SessionArgs {
  std::string out;
  std::vector<std::string> items;
  int frames_per_item = 24;
  uint64_t seed = 1;
  int width = 1280, height = 720;
  double fps = 60;
  std::string codec = "huffyuv";
  double noise = 2.0, blur = 0.6, drift = 0.03, head_mm = 0.8, head_deg = 0.6;
  bool no_distortion = false;
  double bead_diameter = 0;
  std::vector<std::string> occlusions;
  bool quiet = false;
};

void RunSession(const SessionArgs& a) {
  synth::SessionSpec spec;
  spec.out_dir = a.out;
  spec.items = a.items;
  spec.frames_per_item = a.frames_per_item;
  spec.seed = a.seed;
  spec.width_px = a.width;
  spec.height_px = a.height;
  spec.fps = a.fps;
  spec.codec = capture::ParseCodec(a.codec, "--codec");
  spec.lens_distortion = !a.no_distortion;
  spec.scene.effects.noise_sigma_grey = a.noise;
  spec.scene.effects.blur_sigma_px = a.blur;
  spec.scene.effects.lighting_drift_amplitude = a.drift;
  spec.scene.head_motion_mm = a.head_mm;
  spec.scene.head_motion_deg = a.head_deg;
  if (a.bead_diameter > 0) spec.layout.bead_diameter_mm = a.bead_diameter;
  for (const auto& o : a.occlusions) spec.scene.occlusions.push_back(synth::ParseOcclusion(o));
  if (!a.quiet) {
    spec.progress = [](int64_t done, int64_t total) {
      if (done % 50 == 0 || done == total) {
        std::fprintf(stderr, "\rsynth session: %lld / %lld frames", static_cast<long long>(done),
                     static_cast<long long>(total));
        if (done == total) std::fprintf(stderr, "\n");
      }
    };
  }
  const synth::SessionSummary s = synth::WriteSyntheticSession(spec);
  std::printf("wrote %lld frames to %s in %.1f s (%.1f frames/s)\n",
              static_cast<long long>(s.frames), s.video.string().c_str(), s.seconds,
              static_cast<double>(s.frames) / std::max(1e-9, s.seconds));
}

}  // namespace

void RegisterSynthCommands(CLI::App& app) {
  CLI::App* synth = SynthCommand(app);

  auto args = std::make_shared<SessionArgs>();
  CLI::App* session = synth->add_subcommand(
      "session",
      "Render a synthetic session: lossless video (session.afv), station files (rig.json, "
      "beads.json) and ground truth per frame (truth_points.csv, truth_frames.csv); see "
      "docs/synth.md");
  session->add_option("--out", args->out, "Output folder (files in it are never overwritten)")
      ->required();
  session->add_option("--items", args->items, "Corpus items, comma-separated (default: all 34)")
      ->delimiter(',');
  session
      ->add_option("--frames-per-item", args->frames_per_item,
                   "Frames per take (onset 1/4, plateau 1/2, offset 1/4)")
      ->check(CLI::Range(3, 100000));
  session->add_option("--seed", args->seed, "Seed of every random choice");
  session->add_option("--width", args->width, "Image width (px)")->check(CLI::Range(64, 8192));
  session->add_option("--height", args->height, "Image height (px)")->check(CLI::Range(36, 8192));
  session->add_option("--fps", args->fps, "Camera frame rate (timestamps)")
      ->check(CLI::PositiveNumber);
  session->add_option("--codec", args->codec, "Lossless codec: huffyuv, ffv1 or raw")
      ->check(CLI::IsMember({"huffyuv", "ffv1", "raw"}));
  session->add_option("--noise", args->noise, "Sensor noise sigma (grey levels)")
      ->check(CLI::Range(0.0, 50.0));
  session->add_option("--blur", args->blur, "Gaussian blur sigma (px)")
      ->check(CLI::Range(0.0, 10.0));
  session->add_option("--lighting-drift", args->drift, "Lighting drift amplitude (fraction)")
      ->check(CLI::Range(0.0, 0.5));
  session->add_option("--head-motion-mm", args->head_mm, "Head translation amplitude (mm)")
      ->check(CLI::Range(0.0, 20.0));
  session->add_option("--head-motion-deg", args->head_deg, "Head rotation amplitude (degrees)")
      ->check(CLI::Range(0.0, 10.0));
  session->add_flag("--no-distortion", args->no_distortion, "No lens distortion");
  session->add_option("--bead-diameter", args->bead_diameter, "Bead diameter (mm)")
      ->check(CLI::Range(0.5, 10.0));
  session->add_option("--occlude", args->occlusions,
                      "Hide a marker: MARKER:FIRST:LAST[:front|profile], or lose it: "
                      "MARKER:lost:FRAME (repeatable)");
  session->add_flag("--quiet", args->quiet, "No progress on stderr");
  session->callback([args] { RunSession(*args); });

  auto layout_out = std::make_shared<std::string>();
  CLI::App* layout = synth->add_subcommand("layout", "Write the default bead layout (JSON)");
  layout->add_option("--out", *layout_out, "Output file")->required();
  layout->callback([layout_out] {
    WriteFileAtomically(*layout_out, synth::BeadLayoutToJson(synth::DefaultBeadLayout()));
  });

  CLI::App* corpus = synth->add_subcommand("corpus", "List the reference corpus items and targets");
  corpus->callback([] {
    std::printf("id\tipa");
    for (const char* n : synth::ArticulationParams::Names()) std::printf("\t%s", n);
    std::printf("\n");
    for (const auto& it : synth::ReferenceCorpus()) {
      std::printf("%s\t%s", it.id.c_str(), it.ipa.c_str());
      for (double v : it.target.AsArray()) std::printf("\t%.2f", v);
      std::printf("\n");
    }
  });
}

}  // namespace artiface::cli
