// PLACEHOLDER (owner: recon-index): registers the command; replace completely.
#include <stdexcept>

#include "commands.hpp"

namespace quadmotion::cli {

void add_reconstruct_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("reconstruct", "Reconstruct 3D motion from 2D input (paper section 6) (not implemented yet)");
  cmd->allow_extras();
  cmd->callback([] { throw std::runtime_error("quadmotion reconstruct: not implemented yet"); });
}

}  // namespace quadmotion::cli
