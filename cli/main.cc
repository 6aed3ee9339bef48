#include <cstdio>
#include <exception>

#include "cli/commands.h"
#include "util/error.h"

int main(int argc, char** argv) {
  CLI::App app{
      "artiface: the Artiface measurement station for speech-production research.\n"
      "Every step of a session (synthesis, calibration, tracking, modelling) is a subcommand;\n"
      "run `artiface <command> --help` for each."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "artiface 0.1.0");
  artiface::cli::RegisterSynthCommands(app);
  artiface::cli::RegisterSynthCalibrationCommand(*app.get_subcommand("synth"));
  artiface::cli::RegisterCalibCommands(app);
  artiface::cli::RegisterCaptureCommands(app);
  artiface::cli::RegisterTrackCommand(app);
  artiface::cli::RegisterSessionCommands(app);
  artiface::cli::RegisterModelCommands(app);
  artiface::cli::RegisterDemoCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : artiface::cli::kExitBadInput;
  } catch (const artiface::InputError& e) {
    std::fprintf(stderr, "artiface: error: %s\n", e.what());
    return artiface::cli::kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "artiface: failed: %s\n", e.what());
    return artiface::cli::kExitFailure;
  }
  return artiface::cli::kExitOk;
}
