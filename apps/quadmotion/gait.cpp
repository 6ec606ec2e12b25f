// `quadmotion gait FILE|DB`: gait measures per stride and per trial (stride duration and
// frequency, stance, swing, duty factor and limb phase per hoof, stride length, symmetry,
// outlier strides) for 3D files, database trials and 2D keypoint tracks; a table on stdout,
// CSV and JSON per stride, and a Hildebrand footfall plot (SVG and PNG).
#include "quadmotion/gait.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "input_kind.hpp"
#include "noise_note.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::cli {
namespace {

struct GaitArgs {
  std::string input;
  std::vector<std::string> trials;
  std::string markerset, unit, format = "auto";
  double input_fps = 0;
  // 2D input
  bool is_2d = false;
  std::string map, individual;
  double likelihood = 0;
  double az = 90, el = 0;
  // measures
  std::string reference = "lh", cue = "height";
  double belt_speed_m_s = 0;  // 0 = estimate
  gait::GaitOptions options;
  // outputs
  bool json = false, strides = false;
  std::string csv, json_file, figure;
};

// Writes `text` to `path` through a temporary file in the same folder (no half-written file).
void write_text(const std::string& path, const std::string& text) {
  const std::filesystem::path target = io::prepare_output_path(path);
  const std::filesystem::path tmp = target.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out.flush()) {
      std::filesystem::remove(tmp);
      throw InvalidArgument("gait: cannot write " + path);
    }
  }
  std::filesystem::rename(tmp, target);
}

MarkerSet set_for(const GaitArgs& a, const std::string& stored, const Motion& m, const std::string& where) {
  if (!a.markerset.empty()) return resolve_markerset(a.markerset);
  try {
    if (!stored.empty()) return resolve_markerset(stored);
  } catch (const Error&) {
  }
  if (auto d = detect_markerset(m.markers)) return *d;
  throw InvalidArgument(where +
                        ": no built-in marker set with hoof roles fits its markers; gait needs the four "
                        "hooves: pass --markerset NAME|FILE");
}

std::vector<gait::GaitAnalysis> analyse_database(const GaitArgs& a, const gait::GaitOptions& o) {
  Database db = Database::open(a.input, /*read_only=*/true);
  std::vector<TrialInfo> infos;
  if (a.trials.empty()) {
    infos = db.trials();
  } else {
    for (const auto& t : a.trials) {
      auto info = db.find_trial(t);
      if (!info) throw InvalidArgument("gait: no trial '" + t + "' in " + a.input);
      infos.push_back(*info);
    }
  }
  if (infos.empty()) throw InvalidArgument("gait: database " + a.input + " has no trials");
  std::vector<gait::GaitAnalysis> out;
  for (const auto& info : infos) {
    const Motion m = db.load(info.id);
    const MarkerSet set = set_for(a, info.markerset, m, a.input + ": trial '" + info.name + "'");
    auto g = gait::analyse_gait(m, resolve_roles(set, m), o);
    g.trial = info.name;
    g.label = info.label;
    out.push_back(std::move(g));
  }
  return out;
}

gait::GaitAnalysis analyse_file(const GaitArgs& a, const gait::GaitOptions& o) {
  io::ReadOptions ro;
  ro.format = io::parse_format(a.format);
  ro.fps = a.input_fps;
  if (!a.unit.empty()) ro.unit_mm = io::parse_length_unit(a.unit);
  io::Warnings warnings;
  Motion m = io::read_motion(a.input, ro, &warnings);
  for (const auto& w : warnings) fmt::print(stderr, "quadmotion: warning: {}\n", w);
  const MarkerSet set = set_for(a, "", m, a.input);
  return gait::analyse_gait(m, resolve_roles(set, m), o);
}

gait::GaitAnalysis analyse_track(const GaitArgs& a, const gait::GaitOptions& o) {
  io::Read2DOptions ro;
  ro.likelihood_threshold = a.likelihood;
  ro.fps = a.input_fps;
  ro.individual = a.individual;
  io::Warnings warnings;
  Track2D track = io::read_track2d(a.input, ro, &warnings);
  for (const auto& w : warnings) fmt::print(stderr, "quadmotion: warning: {}\n", w);
  if (!(track.fps > 0))
    throw InvalidArgument(a.input + ": the file states no frame rate (no Time column, no sidecar " +
                          io::sidecar_path(a.input).filename().string() + "): pass --input-fps");
  const auto map = reconstruction::resolve_keypoint_map(a.map.empty() ? "horse-dlc" : a.map);
  const reconstruction::Input2D in = reconstruction::input_from_track(track, map, {}, /*min_points=*/1);
  std::vector<float> root;
  if (!in.trunk.empty()) {
    root.resize(static_cast<size_t>(in.frames) * 2);
    for (int64_t f = 0; f < in.frames; ++f) {
      root[f * 2] = in.trunk[f * 4];
      root[f * 2 + 1] = in.trunk[f * 4 + 1];
    }
  }
  auto g = gait::analyse_gait_2d(in.points, root, in.fps, gait::Gait2DView{a.az, a.el}, o,
                                 std::filesystem::path(a.input).stem().string());
  g.source = a.input;
  return g;
}

std::string fmt_stat(const gait::Stat& s, const char* spec = "{:.3f}") {
  if (s.n == 0) return "-";
  return fmt::format(fmt::runtime(std::string(spec) + " ± " + spec), s.mean, s.sd);
}

std::string fmt_num(double x, const char* spec = "{:.1f}") {
  return std::isfinite(x) ? fmt::format(fmt::runtime(spec), x) : "-";
}

void print_summary(const std::vector<gait::GaitAnalysis>& all) {
  report::Table t;
  t.header = {"trial",   "label",    "strides",  "used",     "stride s",
              "freq Hz", "length",   "duty lf",  "duty rf",  "duty lh",
              "duty rh", "phase lf", "phase rf", "phase rh", "SI stance F/H %"};
  for (const auto& g : all) {
    const auto& s = g.summary;
    t.rows.push_back({g.trial, g.label, std::to_string(s.strides), std::to_string(s.used),
                      fmt_stat(s.duration_s), fmt_num(s.frequency_hz.mean, "{:.3f}"),
                      s.length_mm.n ? fmt::format("{:.0f} {}", s.length_mm.mean, g.length_unit) : "-",
                      fmt_num(s.duty[0].mean, "{:.3f}"), fmt_num(s.duty[1].mean, "{:.3f}"),
                      fmt_num(s.duty[2].mean, "{:.3f}"), fmt_num(s.duty[3].mean, "{:.3f}"),
                      fmt_num(s.phase[0].mean, "{:.3f}"), fmt_num(s.phase[1].mean, "{:.3f}"),
                      fmt_num(s.phase[3].mean, "{:.3f}"),
                      fmt_num(s.si_stance_fore) + " / " + fmt_num(s.si_stance_hind)});
  }
  fmt::print("{}", t.to_text());
}

void print_strides(const gait::GaitAnalysis& g) {
  report::Table t;
  t.title = g.trial + ": strides from " + retrieval::kHoofNames[g.reference_hoof] + " strikes";
  t.header = {"stride", "first", "last", "s", "stance lf", "stance rf", "stance lh", "stance rh", "outlier"};
  for (size_t i = 0; i < g.strides.size(); ++i) {
    const auto& s = g.strides[i];
    t.rows.push_back({std::to_string(i), std::to_string(s.first), std::to_string(s.last),
                      fmt::format("{:.3f}", s.duration_s), fmt_num(s.hooves[0].stance_s, "{:.3f}"),
                      fmt_num(s.hooves[1].stance_s, "{:.3f}"), fmt_num(s.hooves[2].stance_s, "{:.3f}"),
                      fmt_num(s.hooves[3].stance_s, "{:.3f}"), s.outlier ? s.outlier_reason : ""});
  }
  fmt::print("{}\n", t.to_text());
}

// The footfall plot of one trial: stance bars over time (seconds), Hildebrand's row order.
report::Footfall footfall(const gait::GaitAnalysis& g) {
  report::Footfall f;
  f.title = fmt::format("{} ({}, {} strides, contacts by {})", g.trial,
                        g.label.empty() ? "no label" : g.label, g.summary.strides, gait::cue_name(g.cue));
  f.x_label = "time (s)";
  f.t0 = 0;
  f.t1 = static_cast<double>(g.frames) / g.fps;
  for (int h = 0; h < 4; ++h)
    for (const auto& c : g.contacts[h])
      f.stances[h].push_back({static_cast<double>(c.first) / g.fps, static_cast<double>(c.last + 1) / g.fps});
  return f;
}

void write_outputs(const GaitArgs& a, const std::vector<gait::GaitAnalysis>& all) {
  if (!a.csv.empty()) {
    std::string text;
    for (size_t i = 0; i < all.size(); ++i) text += all[i].to_csv(i == 0);
    write_text(a.csv, text);
  }
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& g : all) arr.push_back(nlohmann::json::parse(g.to_json()));
  if (!a.json_file.empty()) write_text(a.json_file, arr.dump(2) + "\n");
  if (a.json) fmt::print("{}\n", arr.dump(2));
  if (!a.figure.empty()) {
    std::vector<report::Footfall> panels;
    for (const auto& g : all) panels.push_back(footfall(g));
    std::filesystem::path stem(a.figure);
    if (stem.extension() == ".svg" || stem.extension() == ".png") stem.replace_extension();
    io::prepare_output_path(stem);
    const int height = 120 + 140 * static_cast<int>(panels.size());
    report::gnuplot(report::footfall_script(panels), stem, 1000, height);
    fmt::print(stderr, "wrote {}.svg and {}.png\n", stem.string(), stem.string());
  }
}

void run_gait(GaitArgs& a) {
  gait::GaitOptions o = a.options;
  o.reference_hoof = retrieval::parse_hoof(a.reference);
  o.cue = gait::parse_cue(a.cue);
  if (a.belt_speed_m_s < 0) throw InvalidArgument("gait: --belt-speed must be > 0 m/s");
  if (a.belt_speed_m_s > 0) o.belt_speed_mm_s = 1000.0 * a.belt_speed_m_s;
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("gait: " + error);

  std::vector<gait::GaitAnalysis> all;
  if (a.is_2d) {
    all.push_back(analyse_track(a, o));
  } else if (is_sqlite_file(a.input)) {
    all = analyse_database(a, o);
  } else {
    if (!a.trials.empty()) throw InvalidArgument("gait: --trial needs a database, " + a.input + " is a file");
    all.push_back(analyse_file(a, o));
  }
  for (const auto& g : all)
    if (g.noise_adapted) print_noise_note(g.trial, g.period_s);
  if (!a.json) {
    print_summary(all);
    if (a.strides)
      for (const auto& g : all) print_strides(g);
  }
  write_outputs(a, all);
}

}  // namespace

void add_gait_command(CLI::App& app) {
  auto a = std::make_shared<GaitArgs>();
  CLI::App* c = app.add_subcommand(
      "gait", "Gait measures per stride: duration, stance, swing, duty factor, limb phase, length, symmetry");
  c->add_option("input", a->input, "3D motion file, quadmotion database, or with --2d a 2D keypoint file")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--trial", a->trials, "database trials (name or id; default: all)");
  c->add_flag("--2d", a->is_2d, "the input is a 2D keypoint track (DeepLabCut CSV/H5 or 2D CSV)");
  c->add_option("--map", a->map, "2D: keypoint map, horse-dlc, roles or a JSON file")->capture_default_str();
  c->add_option("--individual", a->individual, "2D: multi-animal DeepLabCut individual");
  c->add_option("--likelihood", a->likelihood, "2D: predictions below this likelihood are missing")
      ->capture_default_str();
  c->add_option("--az", a->az, "2D: camera azimuth relative to the animal, degrees (90 = its left side)")
      ->capture_default_str();
  c->add_option("--el", a->el, "2D: camera elevation, degrees")->capture_default_str();
  c->add_option("--markerset", a->markerset,
                "3D: marker set, built-in name or JSON (default: stored or detected)");
  c->add_option("--format", a->format, "3D file format (default: from the extension)")->capture_default_str();
  c->add_option("--unit", a->unit, "length unit of a file that states none: mm|cm|m");
  c->add_option("--input-fps", a->input_fps,
                "frame rate of the input file, Hz (for files that state none; wins over the file's with a "
                "warning)");
  c->add_option("--reference", a->reference, "reference hoof of the strides and phases: lf, rf, lh, rh")
      ->capture_default_str();
  c->add_option("--cue", a->cue, "contact cue: height (hoof height only) or height+speed")
      ->capture_default_str();
  c->add_option("--height-fraction", a->options.height_fraction,
                "stance while the hoof is within this fraction of its swing height of its floor")
      ->capture_default_str();
  c->add_flag("--overground", a->options.overground, "the ground does not move (no treadmill)");
  c->add_option("--belt-speed", a->belt_speed_m_s,
                "treadmill belt speed, m/s: stride length = belt speed x stride time (default: estimated)");
  c->add_option("--outlier-ratio", a->options.outlier_ratio,
                "strides longer than ratio x median or shorter than median / ratio are outliers")
      ->capture_default_str();
  c->add_flag("--strides", a->strides, "also print each stride");
  c->add_flag("--json", a->json, "print JSON (an array with one object per trial) instead of the table");
  c->add_option("--json-file", a->json_file, "write the JSON to this file");
  c->add_option("--csv", a->csv, "write one row per stride and hoof to this CSV file");
  c->add_option("--figure", a->figure, "Hildebrand footfall plot: writes STEM.svg and STEM.png");
  c->callback([a] { run_gait(*a); });
}

}  // namespace quadmotion::cli
