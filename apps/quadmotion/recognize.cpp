// PLACEHOLDER: `quadmotion recognize` registration until its issue lands.
#include "commands.hpp"

namespace quadmotion::cli {
void add_recognize_command(CLI::App& app) { (void)app; }
}  // namespace quadmotion::cli
