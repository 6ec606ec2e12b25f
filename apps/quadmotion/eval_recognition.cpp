// PLACEHOLDER: `quadmotion eval recognition` registration until its issue lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_eval_recognition_command(CLI::App& eval) { (void)eval; }
}  // namespace quadmotion::cli
