// PLACEHOLDER: `quadmotion search` registration until its issue lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_search_command(CLI::App& app) { (void)app; }
}  // namespace quadmotion::cli
