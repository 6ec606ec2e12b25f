// quadmotion command-line front end. Errors from the library are printed as one line on
// stderr and give exit code 1; usage errors give CLI11's message and exit code 2.
#include <cstdio>
#include <exception>
#include <string>

#include "commands.hpp"
#include "quadmotion/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"quadmotion: search, classify and reconstruct quadruped motion capture"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "quadmotion 0.1.0");
  quadmotion::cli::add_info_command(app);
  quadmotion::cli::add_check_command(app);
  quadmotion::cli::add_db_command(app);
  quadmotion::cli::add_synth_command(app);
  quadmotion::cli::add_demo_command(app);
  quadmotion::cli::add_search_command(app);
  quadmotion::cli::add_cycles_command(app);
  quadmotion::cli::add_gait_command(app);
  quadmotion::cli::add_eval_command(app);
  quadmotion::cli::add_recognize_command(app);
  quadmotion::cli::add_reconstruct_command(app);
  quadmotion::cli::add_calibrate_command(app);
  quadmotion::cli::add_track_command(app);
  quadmotion::cli::add_serve_command(app);
  quadmotion::cli::add_convert_command(app);
  // An unknown first word is named (CLI11 alone would say "A subcommand is required").
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
      known = known || sub->check_name(argv[1]);
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "quadmotion: unknown command '%s'; the commands are: %s (see quadmotion --help)\n",
                   argv[1], names.c_str());
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const quadmotion::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "quadmotion: %s\n", e.what());
    return 1;
  }
  return 0;
}
