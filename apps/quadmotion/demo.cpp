// PLACEHOLDER: `quadmotion demo` registration until its issue lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_demo_command(CLI::App& app) { (void)app; }
}  // namespace quadmotion::cli
