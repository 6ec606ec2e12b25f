// `quadmotion check FILE|DB [--json] [--markerset NAME|FILE]`: the data-quality report
// (prepare::check_quality) of a motion file or of every trial of a database: gaps per
// marker, spikes, near-rigid distances and left/right label swaps. --json prints an array
// with one QualityReport::to_json() object per trial; people get a table and the details.
#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "input_kind.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/progress.hpp"

namespace quadmotion::cli {

namespace {

struct CheckArgs {
  std::string input;
  bool json = false;
  std::string markerset;
  std::string format = "auto";
  double fps = 0;
  std::string unit;
  double max_speed = prepare::QualityOptions{}.max_speed_mm_s;
};

MarkerSet set_for(const std::string& option, const std::string& stored, const Motion& m,
                  const std::string& /*where: unused, the callers' place for messages*/) {
  if (!option.empty()) return resolve_markerset(option);
  if (!stored.empty()) {
    for (const auto& n : builtin_markerset_names())
      if (n == stored) return builtin_markerset(n);
  }
  if (auto d = detect_markerset(m.markers)) return *d;
  // No roles: gaps and spikes are still checked; the quadruped checks need a marker set.
  return db::other_markerset(m.markers);
}

// The line that says which checks a report without roles lacks.
void note_roles(const std::string& trial, const MarkerSet& set, std::vector<std::string>* notes) {
  if (db::has_no_roles(set))
    notes->push_back(trial +
                     ": no marker set with roles fits (marker set 'other'): gaps and spikes only; the "
                     "quadruped checks (rigid distances, left/right swaps) need --markerset NAME|FILE");
}

int64_t longest_gap(const prepare::GapFillSummary& g) {
  int64_t l = 0;
  for (const auto& m : g.markers) l = std::max(l, m.longest_left);
  return l;
}

void print_reports(const std::vector<prepare::QualityReport>& reports) {
  size_t wn = 5;
  for (const auto& r : reports) wn = std::max(wn, r.trial.size());
  fmt::print("{:<{}}  {:>4}  {:>11}  {:>6}  {:>5}  {:>13}\n", "trial", wn, "gaps", "longest gap", "spikes",
             "swaps", "max rigid sd");
  for (const auto& r : reports) {
    int gaps = 0;
    for (const auto& m : r.gaps.markers) gaps += m.left + m.filled;
    double sd = 0;
    for (const auto& p : r.rigid) sd = std::max(sd, p.sd_mm);
    fmt::print("{:<{}}  {:>4}  {:>11}  {:>6}  {:>5}  {:>10.1f} mm\n", r.trial, wn, gaps, longest_gap(r.gaps),
               r.spikes.size(), r.swaps.size(), sd);
  }
  for (const auto& r : reports) {
    for (const auto& s : r.swaps)
      fmt::print("{}: swap {} <-> {} frames {}-{} (confidence {:.2f})\n", r.trial, s.marker_a, s.marker_b,
                 s.first_frame, s.last_frame, s.confidence);
    for (const auto& p : r.rigid)
      fmt::print("{}: rigid {}-{} mean {:.1f} mm, sd {:.1f} mm, range {:.1f}-{:.1f} mm\n", r.trial,
                 p.marker_a, p.marker_b, p.mean_mm, p.sd_mm, p.min_mm, p.max_mm);
    for (const auto& g : r.gaps.markers)
      if (g.left + g.filled > 0)
        fmt::print("{}: gaps {}: {} gap(s), {} missing frames, longest {}\n", r.trial, g.marker,
                   g.left + g.filled, g.frames_left, g.longest_left);
    const size_t kMaxSpikes = 10;
    for (size_t i = 0; i < r.spikes.size() && i < kMaxSpikes; ++i)
      fmt::print("{}: spike {} frame {} jump {:.1f} mm\n", r.trial, r.spikes[i].marker, r.spikes[i].frame,
                 r.spikes[i].jump_mm);
    if (r.spikes.size() > kMaxSpikes) fmt::print("{}: ... {} spikes in all\n", r.trial, r.spikes.size());
  }
}

void run_check(const CheckArgs& a) {
  prepare::QualityOptions qo;
  if (!(a.max_speed > 0)) throw InvalidArgument("--max-speed must be positive");
  qo.max_speed_mm_s = a.max_speed;
  std::vector<prepare::QualityReport> reports;
  std::vector<std::string> notes;
  if (is_sqlite_file(a.input)) {
    Database db = Database::open(a.input, true);
    auto trials = db.trials();
    Progress bar("check", static_cast<int64_t>(trials.size()));
    for (const auto& t : trials) {
      Motion m = db.load(t.id);
      MarkerSet set = set_for(a.markerset, t.markerset, m, a.input + ": trial '" + t.name + "'");
      note_roles(t.name, set, &notes);
      auto r = prepare::check_quality(m, set, qo);
      r.trial = t.name;
      reports.push_back(std::move(r));
      bar.add();
    }
  } else {
    io::ReadOptions o;
    o.format = io::parse_format(a.format);
    o.fps = a.fps;
    if (!a.unit.empty()) o.unit_mm = io::parse_length_unit(a.unit);
    io::Warnings warnings;
    Motion m = io::read_motion(a.input, o, &warnings);
    for (const auto& w : warnings) fmt::print(stderr, "quadmotion: warning: {}\n", w);
    MarkerSet set = set_for(a.markerset, "", m, a.input);
    note_roles(m.meta.name, set, &notes);
    auto r = prepare::check_quality(m, set, qo);
    if (r.trial.empty()) r.trial = m.meta.name;
    reports.push_back(std::move(r));
  }
  for (const auto& n : notes) fmt::print(stderr, "note: {}\n", n);
  if (a.json) {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& r : reports) arr.push_back(nlohmann::json::parse(r.to_json()));
    fmt::print("{}\n", arr.dump(2));
    return;
  }
  print_reports(reports);
}

}  // namespace

void add_check_command(CLI::App& app) {
  auto a = std::make_shared<CheckArgs>();
  CLI::App* c =
      app.add_subcommand("check", "Data-quality report (gaps, spikes, rigid distances, label swaps)");
  c->add_option("input", a->input, "Motion file or quadmotion database")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_flag("--json", a->json, "Print a JSON array with one quality report per trial");
  c->add_option("--markerset", a->markerset,
                "Marker set: built-in name or JSON file (default: stored or detected)");
  c->add_option("--format", a->format, "Input format of a motion file")->capture_default_str();
  c->add_option(
      "--input-fps,--fps", a->fps,
      "Frame rate of the file, Hz: for files that state none, or wins over the file's with a warning");
  c->add_option("--unit", a->unit, "Length unit of a file that states none (BVH, dog joints, CSV): mm|cm|m");
  c->add_option("--max-speed", a->max_speed, "Speed (mm/s) above which a jump is a spike")
      ->capture_default_str();
  c->callback([a] { run_check(*a); });
}

}  // namespace quadmotion::cli
