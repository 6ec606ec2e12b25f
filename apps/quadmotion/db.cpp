// PLACEHOLDER: `quadmotion db` registration until the data-layer work lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_db_command(CLI::App& app) { (void)app; }
}  // namespace quadmotion::cli
