// PLACEHOLDER: `quadmotion cycles` registration until its issue lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_cycles_command(CLI::App& app) { (void)app; }
}  // namespace quadmotion::cli
