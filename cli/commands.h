// The artiface command: each module's subcommands are registered by one function, defined
// in cli/cmd_<module>.cc, so that the command tree grows without touching main.cc's logic.
#pragma once

#include <CLI/CLI.hpp>

namespace artiface::cli {

void RegisterModelCommands(CLI::App& app);
void RegisterDemoCommand(CLI::App& app);
void RegisterSynthCommands(CLI::App& app);
void RegisterSessionCommands(CLI::App& app);
void RegisterCalibCommands(CLI::App& app);
void RegisterCaptureCommands(CLI::App& app);
void RegisterTrackCommand(CLI::App& app);
/// Adds `synth calibration` under the existing `synth` subcommand.
void RegisterSynthCalibrationCommand(CLI::App& synth_subcommand);

/// Exit codes shared by every subcommand.
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,     // the work could not be done (a fit failed, a device error)
  kExitBadInput = 2,    // bad options, files or data: the message names what is wrong
  kExitCancelled = 130  // interrupted
};

}  // namespace artiface::cli
