// The quadmotion CLI: one file per subcommand, each registering itself on the app. The
// subcommands only parse options, call the library and print; no algorithms live here.
#pragma once

#include <CLI/CLI.hpp>

namespace quadmotion::cli {

// Each add_*_command adds one subcommand (and its callback) to `app`.
void add_info_command(CLI::App& app);
void add_check_command(CLI::App& app);
void add_db_command(CLI::App& app);
void add_synth_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_search_command(CLI::App& app);
void add_cycles_command(CLI::App& app);
void add_gait_command(CLI::App& app);  // gait.cpp
void add_eval_command(CLI::App& app);
void add_recognize_command(CLI::App& app);
// Subcommands of `eval` (called by add_eval_command on the `eval` parent).
void add_eval_recognition_command(CLI::App& eval);
void add_eval_recognition2d_command(CLI::App& eval);
void add_eval_reconstruction_command(CLI::App& eval);
void add_reconstruct_command(CLI::App& app);
void add_calibrate_command(CLI::App& app);
void add_track_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_serve_command(CLI::App& app);  // serve.cpp

}  // namespace quadmotion::cli
