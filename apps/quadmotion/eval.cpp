// PLACEHOLDER: `quadmotion eval` registration until its issue lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_eval_command(CLI::App& app) { (void)app; }
}  // namespace quadmotion::cli
