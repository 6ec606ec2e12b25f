// PLACEHOLDER: `quadmotion synth` registration until its issue lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_synth_command(CLI::App& app) { (void)app; }
}  // namespace quadmotion::cli
