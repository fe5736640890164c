// The `tress` command line: one CLI11 app with a subcommand per use (render, bsdf, groom,
// compare). Each subcommand lives in its own cli_*.cpp and registers itself through one of the
// functions below; `run` parses and returns the process exit code.
#pragma once

#include <CLI/CLI.hpp>

namespace tress::cli {

/// Registers a subcommand; when it runs, it stores its exit code in *exit_code.
void add_render_command(CLI::App& app, int* exit_code);
void add_groom_command(CLI::App& app, int* exit_code);
void add_bsdf_command(CLI::App& app, int* exit_code);
void add_compare_command(CLI::App& app, int* exit_code);

/// The command line of this run, as one string (for image metadata).
const std::string& command_line();

/// Parses argv, runs the chosen subcommand, returns the exit code.
int run(int argc, char** argv);

}  // namespace tress::cli
