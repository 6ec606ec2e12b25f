// PLACEHOLDER (owner: recon-index): registers the command; replace completely.
#include <stdexcept>

#include "commands.hpp"

namespace quadmotion::cli {

void add_eval_recognition2d_command(CLI::App& eval) {
  CLI::App* cmd = eval.add_subcommand("recognition-2d", "Recognition from synthetic 2D views (paper 7.2) (not implemented yet)");
  cmd->allow_extras();
  cmd->callback([] { throw std::runtime_error("quadmotion recognition-2d: not implemented yet"); });
}

}  // namespace quadmotion::cli
