// The calibration commands end to end through CLI11: synthesise, calibrate, triangulate.
#include <filesystem>
#include <fstream>
#include <vector>

#include <CLI/CLI.hpp>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calib/calib_io.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {
void RegisterCalibCommands(CLI::App& app);
void RegisterSynthCalibrationCommand(CLI::App& synth_subcommand);
}  // namespace artiface::cli

namespace artiface {
namespace {

using ::testing::HasSubstr;

void RunArtiface(std::vector<std::string> args) {
  CLI::App app{"artiface"};
  app.require_subcommand(1);
  cli::RegisterCalibCommands(app);
  CLI::App* synth = app.add_subcommand("synth", "synthetic data");
  cli::RegisterSynthCalibrationCommand(*synth);
  args.insert(args.begin(), "artiface");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  app.parse(static_cast<int>(argv.size()), argv.data());
}

TEST(CalibCli, SynthCalibrateTriangulate) {
  const auto dir = std::filesystem::temp_directory_path() / "artiface_calib_cli_test";
  std::filesystem::remove_all(dir);
  RunArtiface(
      {"synth", "calibration", "--out", (dir / "seq").string(), "--kind", "dots", "--frames", "6"});
  std::filesystem::create_directories(dir / "img");
  for (const auto& e : std::filesystem::directory_iterator(dir / "seq")) {
    if (e.path().extension() == ".png") {
      std::filesystem::rename(e.path(), dir / "img" / e.path().filename());
    }
  }
  const std::string out = (dir / "calib.json").string();
  // Bad input first: a malformed rig, and no file is written.
  WriteFileAtomically(dir / "bad_rig.json", "{\"format\": \"artiface-rig\", \"version\": 1}");
  try {
    RunArtiface({"calibrate", "--rig", (dir / "bad_rig.json").string(), "--object",
                 (dir / "seq" / "object.txt").string(), "--images", (dir / "img").string(),
                 "--seeds", (dir / "seq" / "seeds.txt").string(), "--out", out});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'camera': missing"));
  }
  EXPECT_FALSE(std::filesystem::exists(out));
  RunArtiface({"calibrate", "--rig", (dir / "seq" / "rig.json").string(), "--object",
               (dir / "seq" / "object.txt").string(), "--images", (dir / "img").string(), "--seeds",
               (dir / "seq" / "seeds.txt").string(), "--out", out});
  ASSERT_TRUE(std::filesystem::exists(out));
  const calib::CalibrationFile c = calib::LoadCalibration(out);
  // A world point seen in both views comes back within 0.05 mm.
  const Eigen::Vector3d p(-70, 10, 600);
  const auto f = c.cameras[0].Project(p), s = c.cameras[1].Project(p);
  ASSERT_TRUE(f && s);
  WriteFileAtomically(dir / "pts.csv", "# id,fx,fy,px,py\nA," + std::to_string(f->x()) + "," +
                                           std::to_string(f->y()) + "," + std::to_string(s->x()) +
                                           "," + std::to_string(s->y()) + "\n");
  RunArtiface({"triangulate", "--calib", out, "--points", (dir / "pts.csv").string(), "--out",
               (dir / "xyz.csv").string()});
  const std::string csv = ReadFile(dir / "xyz.csv");
  EXPECT_THAT(csv, HasSubstr("A,-70.00"));
  EXPECT_THAT(csv, HasSubstr(",ok"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace artiface
