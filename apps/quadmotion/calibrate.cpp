// PLACEHOLDER (owner: camera): registers the command; replace completely.
#include <stdexcept>

#include "commands.hpp"

namespace quadmotion::cli {

void add_calibrate_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("calibrate", "Camera intrinsics from 2D-3D correspondences (not implemented yet)");
  cmd->allow_extras();
  cmd->callback([] { throw std::runtime_error("quadmotion calibrate: not implemented yet"); });
}

}  // namespace quadmotion::cli
