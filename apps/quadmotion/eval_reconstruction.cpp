// PLACEHOLDER (owner: recon-solver): registers the command; replace completely.
#include <stdexcept>

#include "commands.hpp"

namespace quadmotion::cli {

void add_eval_reconstruction_command(CLI::App& eval) {
  CLI::App* cmd = eval.add_subcommand("reconstruction", "Reconstruction error per view (paper Fig. 6) (not implemented yet)");
  cmd->allow_extras();
  cmd->callback([] { throw std::runtime_error("quadmotion reconstruction: not implemented yet"); });
}

}  // namespace quadmotion::cli
