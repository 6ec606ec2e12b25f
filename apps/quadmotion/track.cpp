// PLACEHOLDER (owner: video): registers the command; replace completely.
#include <stdexcept>

#include "commands.hpp"

namespace quadmotion::cli {

void add_track_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("track", "Track markers in a video (not implemented yet)");
  cmd->allow_extras();
  cmd->callback([] { throw std::runtime_error("quadmotion track: not implemented yet"); });
}

}  // namespace quadmotion::cli
