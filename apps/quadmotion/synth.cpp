// `quadmotion synth`: create a synthetic quadruped motion database.
#include "quadmotion/synth.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "quadmotion/error.hpp"

namespace quadmotion::cli {
namespace {

struct SynthArgs {
  std::string out;
  std::string gaits = "walk,trot";
  bool force = false;
  bool json = false;
  synth::SynthOptions options;
};

void run_synth(const SynthArgs& a) {
  synth::SynthOptions o = a.options;
  o.gaits.clear();
  std::stringstream ss(a.gaits);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) o.gaits.push_back(synth::parse_gait(item));
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument(error);
  const auto sum = synth::create_database(o, a.out, a.force, true);
  if (a.json) {
    std::printf("%s\n", sum.to_json().c_str());
    return;
  }
  std::printf("%s: %lld trials, %lld frames (%d horses x %zu gaits x %d trials x %g s at %g Hz, seed %llu)\n",
              a.out.c_str(), static_cast<long long>(sum.trials), static_cast<long long>(sum.frames), o.horses,
              o.gaits.size(), o.trials, o.seconds, o.fps, static_cast<unsigned long long>(o.seed));
  std::printf(
      "%.3f s, %.0f frames/s generated and stored (generation alone %.3f s; %.0f frames per CPU second)\n",
      sum.seconds, sum.frames_per_second, sum.generate_seconds, sum.frames_per_cpu_second);
}

}  // namespace

void add_synth_command(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  auto* cmd = app.add_subcommand(
      "synth", "Create a synthetic quadruped motion database (default: the paper's DB_quad)");
  auto& o = args->options;
  cmd->add_option("-o,--output", args->out, "Database file to create (.qmdb)")->required();
  cmd->add_option("--horses", o.horses, "Number of horses (subjects)")->capture_default_str();
  cmd->add_option("--gaits", args->gaits, "Comma-separated gaits: walk,trot,pace,canter,gallop,tolt")
      ->capture_default_str();
  cmd->add_option("--trials", o.trials, "Trials per horse and gait")->capture_default_str();
  cmd->add_option("--seconds", o.seconds, "Duration of each trial (s)")->capture_default_str();
  cmd->add_option("--fps", o.fps, "Frame rate (Hz)")->capture_default_str();
  cmd->add_option("--seed", o.seed, "Random seed (same seed, same bytes)")->capture_default_str();
  cmd->add_option("--markerset", o.markerset, "horse14 (the paper's 14 markers) or horse-vhdc (7)")
      ->capture_default_str();
  cmd->add_option("--noise-mm", o.noise_mm, "Measurement noise, standard deviation per coordinate (mm)")
      ->capture_default_str();
  cmd->add_option("--gaps", o.gaps, "Fraction of marker samples missing, in NaN runs of 0.05-0.3 s")
      ->capture_default_str();
  cmd->add_flag("--overground", o.overground, "Forward travel instead of a treadmill");
  cmd->add_option("--curve-radius", o.curve_radius_m, "Overground path radius in metres (0 = straight)")
      ->capture_default_str();
  cmd->add_option("--session", o.session, "Session name of every trial")->capture_default_str();
  cmd->add_flag("--force", args->force, "Overwrite an existing database");
  cmd->add_flag("--json", args->json,
                "Print the summary as JSON: trials, frames, seconds, generate_seconds, "
                "frames_per_second, cpu_seconds, frames_per_cpu_second");
  cmd->callback([args] { run_synth(*args); });
}

}  // namespace quadmotion::cli
