// `quadmotion cycles DB`: hoof strikes and stride cycles of the trials of a database, stored
// as annotations (source "cycles") and summarised per trial as a table or JSON.
#include "quadmotion/cycles.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "noise_note.hpp"
#include "quadmotion/cycle_events.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

namespace quadmotion::cli {
namespace {

struct CyclesArgs {
  std::string db;
  std::vector<std::string> trials;
  std::string hoof = "lf";
  bool json = false;
  bool no_store = false;
  bool overground = false;
  std::string c3d_dir;  // --c3d DIR: one C3D per trial with the hoof events
};

void run_cycles(const CyclesArgs& a) {
  retrieval::CycleOptions options;
  options.reference_hoof = retrieval::parse_hoof(a.hoof);
  options.overground = a.overground;
  Database db = Database::open(a.db, /*read_only=*/a.no_store);
  std::vector<int64_t> ids;
  for (const auto& t : a.trials) {
    auto info = db.find_trial(t);
    if (!info) throw InvalidArgument("cycles: no trial '" + t + "' in " + a.db);
    ids.push_back(info->id);
  }
  if (ids.empty() && db.trials().empty())
    throw InvalidArgument("cycles: database " + a.db + " has no trials");
  const auto results = retrieval::detect_cycles(db, options, ids, !a.no_store);
  for (const auto& r : results)
    if (r.noise_adapted) print_noise_note(r.trial, r.period_s);
  if (!a.c3d_dir.empty()) {
    // Each trial's markers with its strikes and lift-offs as C3D events (Foot Strike / Foot
    // Off, contexts Left / Right), for other C3D tools.
    std::error_code ec;
    std::filesystem::create_directories(a.c3d_dir, ec);
    if (ec) throw Error("cycles: --c3d: cannot create the folder " + a.c3d_dir + ": " + ec.message());
    for (const auto& r : results) {
      Motion m = db.load(r.trial_id);
      m.events = retrieval::hoof_events(r, m.first_frame);
      const auto path = std::filesystem::path(a.c3d_dir) / (r.trial + ".c3d");
      io::write_c3d(m, path);
      if (!a.json) fmt::print(stderr, "wrote {} ({} events)\n", path.string(), m.events.size());
    }
  }

  if (a.json) {
    nlohmann::json j;
    j["database"] = a.db;
    j["reference_hoof"] = retrieval::kHoofNames[options.reference_hoof];
    j["stored"] = !a.no_store;
    j["trials"] = nlohmann::json::array();
    for (const auto& r : results) j["trials"].push_back(nlohmann::json::parse(r.to_json()));
    fmt::print("{}\n", j.dump(2));
    return;
  }
  std::vector<std::vector<std::string>> rows;
  rows.push_back(
      {"trial", "label", "fps", "strikes", "strides", "mean s", "sd s", "cv %", "freq Hz", "belt mm/s"});
  for (const auto& r : results) {
    const auto& h = r.hooves[options.reference_hoof];
    rows.push_back({r.trial, r.label, fmt::format("{:g}", r.fps), std::to_string(h.strikes.size()),
                    std::to_string(r.stride.strides), fmt::format("{:.3f}", r.stride.mean_s),
                    fmt::format("{:.3f}", r.stride.sd_s), fmt::format("{:.1f}", 100 * r.stride.cv),
                    fmt::format("{:.3f}", r.stride.frequency_hz),
                    fmt::format("{:.0f}", std::hypot(r.belt_velocity_mm_s[0], r.belt_velocity_mm_s[1]))});
  }
  std::vector<size_t> width(rows[0].size(), 0);
  for (const auto& row : rows)
    for (size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  fmt::print("stride cycles of hoof {} ({} trials{})\n", retrieval::kHoofNames[options.reference_hoof],
             results.size(), a.no_store ? ", not stored" : ", stored as annotations");
  for (const auto& row : rows) {
    std::string line;
    for (size_t c = 0; c < row.size(); ++c) {
      // First two columns left-aligned (names), numbers right-aligned.
      line += c < 2 ? fmt::format("{:<{}}", row[c], width[c]) : fmt::format("{:>{}}", row[c], width[c]);
      if (c + 1 < row.size()) line += "  ";
    }
    fmt::print("{}\n", line);
  }
}

}  // namespace

void add_cycles_command(CLI::App& app) {
  auto args = std::make_shared<CyclesArgs>();
  CLI::App* cmd = app.add_subcommand(
      "cycles", "Detect hoof strikes and stride cycles, store them as annotations, summarise per trial");
  cmd->add_option("db", args->db, "database file")->required();
  cmd->add_option("--trial", args->trials, "trial name or id (repeatable; default: all)");
  cmd->add_option("--hoof", args->hoof, "reference hoof of the strides: lf, rf, lh or rh")
      ->capture_default_str();
  cmd->add_flag("--json", args->json,
                "JSON output (per trial and hoof: contacts, strikes, cycles, statistics)");
  cmd->add_flag("--no-store", args->no_store, "do not write annotations (opens the database read-only)");
  cmd->add_flag("--overground", args->overground, "the ground does not move (no belt velocity estimate)");
  cmd->add_option("--c3d", args->c3d_dir,
                  "write DIR/<trial>.c3d per trial: its markers with the hoof events (Foot Strike / Foot "
                  "Off, Left / Right)");
  cmd->callback([args] { run_cycles(*args); });
}

}  // namespace quadmotion::cli
