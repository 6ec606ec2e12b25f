// `quadmotion db create|import|list|show|export|rm`: the motion database from the command
// line. Machine output (--json) uses the keys documented in docs/cli-data.md; people get
// aligned tables. All work is done by the library (Database, db::import_files, io writers).
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/io_formats.hpp"
#include "quadmotion/progress.hpp"

namespace quadmotion::cli {

namespace {

// The format table's rows that import reads (3D) and export writes.
bool reads_3d(const io::FormatSpec& s) { return s.read != nullptr; }
bool writes_3d(const io::FormatSpec& s) { return s.write != nullptr; }

// Prints rows as a table with columns padded to their widest cell (numbers right-aligned).
void print_table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                 const std::vector<bool>& right = {}) {
  std::vector<size_t> w(header.size());
  for (size_t c = 0; c < header.size(); ++c) w[c] = header[c].size();
  for (const auto& r : rows)
    for (size_t c = 0; c < r.size() && c < w.size(); ++c) w[c] = std::max(w[c], r[c].size());
  auto line = [&](const std::vector<std::string>& r) {
    std::string s;
    for (size_t c = 0; c < r.size(); ++c) {
      const bool ra = c < right.size() && right[c];
      s += ra ? fmt::format("{:>{}}", r[c], w[c]) : fmt::format("{:<{}}", r[c], w[c]);
      if (c + 1 < r.size()) s += "  ";
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    fmt::print("{}\n", s);
  };
  line(header);
  for (const auto& r : rows) line(r);
}

std::string num(double v) { return fmt::format("{:g}", v); }

TrialInfo find_or_fail(const Database& db, const std::string& trial) {
  auto t = db.find_trial(trial);
  if (!t)
    throw InvalidArgument(db.path().string() + ": no trial '" + trial +
                          "' (give an id or a name; see db list)");
  return *t;
}

nlohmann::json trial_json(const TrialInfo& t) {
  return {{"id", t.id},       {"name", t.name}, {"subject", t.subject}, {"session", t.session},
          {"label", t.label}, {"take", t.take}, {"fps", t.fps},         {"frames", t.frames}};
}

// ---- create ----
struct CreateArgs {
  std::string db;
  bool force = false;
};

void run_create(const CreateArgs& a) {
  Database db = Database::create(a.db, a.force);
  fmt::print("created {} (schema version {})\n", a.db, Database::kSchemaVersion);
}

// ---- import ----
struct ImportArgs {
  std::string db;
  std::vector<std::string> files;
  std::string format = "auto";
  db::ImportOptions options;
  bool json = false;
};

void run_import(ImportArgs& a) {
  a.options.format = io::parse_format(a.format);
  std::string why;
  if (!a.options.IsValid(&why)) throw InvalidArgument(why);
  Database db = Database::open(a.db);
  std::vector<std::filesystem::path> files(a.files.begin(), a.files.end());
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<db::ImportSummary> sums;
  {
    Progress bar("import", static_cast<int64_t>(files.size()));
    sums = db::import_files(db, files, a.options, [&](size_t done, size_t, const db::ImportSummary&) {
      bar.update(static_cast<int64_t>(done));
    });
    bar.finish();
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int64_t frames = 0;
  for (const auto& s : sums) frames += s.frames;
  if (a.json) {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& s : sums)
      arr.push_back({{"file", s.file},
                     {"id", s.trial},
                     {"name", s.name},
                     {"subject", s.meta.subject},
                     {"session", s.meta.session},
                     {"label", s.meta.label},
                     {"take", s.meta.take},
                     {"markerset", s.markerset},
                     {"fps", s.fps},
                     {"source_fps", s.source_fps},
                     {"frames", s.frames},
                     {"gaps_filled", s.gaps_filled},
                     {"gaps_left", s.gaps_left},
                     {"swaps_fixed", s.swaps_fixed},
                     {"missing_fraction", s.missing_fraction},
                     {"warnings", s.warnings}});
    fmt::print("{}\n", arr.dump(2));
    return;
  }
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : sums)
    rows.push_back({std::to_string(s.trial), s.name, s.meta.subject, s.meta.session, s.meta.label,
                    s.meta.take, s.markerset, num(s.fps), std::to_string(s.frames),
                    std::to_string(s.gaps_filled), std::to_string(s.gaps_left), std::to_string(s.swaps_fixed),
                    std::to_string(s.warnings.size())});
  print_table({"id", "name", "subject", "session", "label", "take", "markerset", "fps", "frames", "filled",
               "left", "swaps", "warnings"},
              rows, {true, false, false, false, false, false, false, true, true, true, true, true, true});
  for (const auto& s : sums)
    for (const auto& w : s.warnings)  // the readers' warnings name the file already
      if (w.rfind(s.file + ":", 0) == 0)
        fmt::print("warning: {}\n", w);
      else
        fmt::print("warning: {}: {}\n", s.file, w);
  fmt::print("imported {} trial{} ({} frames) into {} in {:.2f} s\n", sums.size(),
             sums.size() == 1 ? "" : "s", frames, a.db, secs);
}

// ---- list ----
struct ListArgs {
  std::string db;
  bool json = false;
};

void run_list(const ListArgs& a) {
  Database db = Database::open(a.db, true);
  auto trials = db.trials();
  if (a.json) {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& t : trials) arr.push_back(trial_json(t));
    fmt::print("{}\n", arr.dump(2));
    return;
  }
  std::vector<std::vector<std::string>> rows;
  int64_t frames = 0;
  for (const auto& t : trials) {
    rows.push_back({std::to_string(t.id), t.name, t.subject, t.session, t.label, t.take, num(t.fps),
                    std::to_string(t.frames)});
    frames += t.frames;
  }
  print_table({"id", "name", "subject", "session", "label", "take", "fps", "frames"}, rows,
              {true, false, false, false, false, false, true, true});
  fmt::print("{} trial{}, {} frames\n", trials.size(), trials.size() == 1 ? "" : "s", frames);
}

// ---- show ----
struct ShowArgs {
  std::string db, trial;
  bool json = false;
};

void run_show(const ShowArgs& a) {
  Database db = Database::open(a.db, true);
  TrialInfo t = find_or_fail(db, a.trial);
  std::map<std::string, int64_t> counts;
  for (const auto& an : db.annotations(t.id)) ++counts[an.kind];
  const double duration = t.fps > 0 ? static_cast<double>(t.frames) / t.fps : 0.0;
  if (a.json) {
    nlohmann::json j = trial_json(t);
    j["duration_s"] = duration;
    j["markerset"] = t.markerset;
    j["source"] = t.source;
    j["imported_at"] = t.imported_at;
    j["markers"] = t.markers;
    j["annotations"] = nlohmann::json::object();
    for (const auto& [k, n] : counts) j["annotations"][k] = n;
    fmt::print("{}\n", j.dump(2));
    return;
  }
  auto kv = [](const char* k, const std::string& v) { fmt::print("{:<12}{}\n", k, v); };
  kv("id", std::to_string(t.id));
  kv("name", t.name);
  kv("subject", t.subject);
  kv("session", t.session);
  kv("label", t.label);
  kv("take", t.take);
  kv("fps", num(t.fps));
  kv("frames", std::to_string(t.frames));
  kv("duration", fmt::format("{:.3f} s", duration));
  kv("markerset", t.markerset);
  kv("source", t.source);
  kv("imported", t.imported_at);
  std::string names;
  for (size_t i = 0; i < t.markers.size(); ++i) names += (i ? ", " : "") + t.markers[i];
  kv("markers", fmt::format("{} ({})", t.markers.size(), names));
  if (counts.empty()) {
    kv("annotations", "none");
  } else {
    std::string s;
    for (const auto& [k, n] : counts) s += (s.empty() ? "" : ", ") + fmt::format("{} {}", n, k);
    kv("annotations", s);
  }
}

// ---- export ----
struct ExportArgs {
  std::string db, trial, format, out;
};

void run_export(const ExportArgs& a) {
  std::string fmt_name = a.format;
  if (fmt_name.empty()) {
    std::string ext = std::filesystem::path(a.out).extension().string();
    if (!ext.empty()) fmt_name = ext.substr(1);
  }
  const io::FormatSpec* spec = nullptr;
  for (const io::FormatSpec& s : io::formats())
    if (writes_3d(s) && s.name == fmt_name) spec = &s;
  if (!spec)
    throw InvalidArgument("export format must be " + io::format_list(writes_3d, ", ", " or ") + ", found '" +
                          fmt_name + "'");
  Database db = Database::open(a.db, true);
  TrialInfo t = find_or_fail(db, a.trial);
  Motion m = db.load(t.id);
  // The writers write beside the target and rename, so a failure never leaves a half-written
  // file; a missing folder is made under the current directory or named in the error.
  const std::filesystem::path out = io::prepare_output_path(a.out);
  spec->write(m, out);
  fmt::print("exported trial {} ({}, {} frames, {} markers) to {}\n", t.id, t.name, t.frames,
             t.markers.size(), a.out);
}

// ---- rm ----
struct RmArgs {
  std::string db, trial;
};

void run_rm(const RmArgs& a) {
  Database db = Database::open(a.db);
  TrialInfo t = find_or_fail(db, a.trial);
  db.remove_trial(t.id);
  fmt::print("removed trial {} ({})\n", t.id, t.name);
}

}  // namespace

void add_db_command(CLI::App& app) {
  CLI::App* dbc = app.add_subcommand("db", "Create and manage a motion database (SQLite file)");
  dbc->require_subcommand(1);

  {
    auto a = std::make_shared<CreateArgs>();
    CLI::App* c = dbc->add_subcommand("create", "Create an empty database");
    c->add_option("db", a->db, "Database file (e.g. motions.qmdb)")->required();
    c->add_flag("--force", a->force, "Replace an existing file");
    c->callback([a] { run_create(*a); });
  }
  {
    auto a = std::make_shared<ImportArgs>();
    auto& o = a->options;
    CLI::App* c = dbc->add_subcommand("import", "Import motion files (one transaction for the whole batch)");
    c->add_option("db", a->db, "Database file")->required()->check(CLI::ExistingFile);
    c->add_option("files", a->files, "Motion files")->required()->check(CLI::ExistingFile);
    c->add_option("--format", a->format, "auto|" + io::format_list(reads_3d, "|", "|"))
        ->capture_default_str();
    c->add_option("--markerset", o.markerset, "Marker set: built-in name or JSON file (default: detect)");
    c->add_option("--meta-from-name", o.meta_from_name,
                  "File-name template with {subject} {session} {label} {take}, e.g. "
                  "{subject}_{session}_{label}{take}_kinematics");
    c->add_option("--subject", o.subject, "Subject (overrides the template)");
    c->add_option("--session", o.session, "Session (overrides the template)");
    c->add_option("--label", o.label, "Class label (overrides the template)");
    c->add_option("--take", o.take, "Take (overrides the template)");
    c->add_option("--input-fps,--fps", o.fps,
                  "Frame rate of the files, Hz: for files without one, or wins over a file's with a warning");
    c->add_option_function<std::string>(
        "--unit", [a](const std::string& u) { a->options.unit_mm = io::parse_length_unit(u); },
        "Length unit of files that state none (BVH, dog joints, CSV): mm|cm|m");
    c->add_option("--resample", o.resample_hz, "Resample every trial to this rate in Hz (0 = no)");
    c->add_option("--max-gap", o.max_gap_seconds, "Fill gaps up to this many seconds")->capture_default_str();
    c->add_flag("--fix-swaps", o.fix_swaps,
                "Repair left/right label swaps (recorded as swap-fix annotations)");
    c->add_flag("--json", a->json, "Print the per-file summaries as JSON");
    c->callback([a] { run_import(*a); });
  }
  {
    auto a = std::make_shared<ListArgs>();
    CLI::App* c = dbc->add_subcommand("list", "List the trials");
    c->add_option("db", a->db, "Database file")->required()->check(CLI::ExistingFile);
    c->add_flag("--json", a->json, "JSON array of {id, name, subject, session, label, take, fps, frames}");
    c->callback([a] { run_list(*a); });
  }
  {
    auto a = std::make_shared<ShowArgs>();
    CLI::App* c = dbc->add_subcommand("show", "Show one trial: metadata, markers, annotation counts");
    c->add_option("db", a->db, "Database file")->required()->check(CLI::ExistingFile);
    c->add_option("trial", a->trial, "Trial id or name")->required();
    c->add_flag("--json", a->json, "Print JSON");
    c->callback([a] { run_show(*a); });
  }
  {
    auto a = std::make_shared<ExportArgs>();
    CLI::App* c = dbc->add_subcommand("export", "Write one trial to a CSV, TRC or C3D file");
    c->add_option("db", a->db, "Database file")->required()->check(CLI::ExistingFile);
    c->add_option("trial", a->trial, "Trial id or name")->required();
    c->add_option("--format", a->format,
                  io::format_list(writes_3d, "|", "|") + " (default: from the output's extension)");
    c->add_option("-o,--output", a->out, "Output file")->required();
    c->callback([a] { run_export(*a); });
  }
  {
    auto a = std::make_shared<RmArgs>();
    CLI::App* c = dbc->add_subcommand("rm", "Remove a trial and its annotations");
    c->add_option("db", a->db, "Database file")->required()->check(CLI::ExistingFile);
    c->add_option("trial", a->trial, "Trial id or name")->required();
    c->callback([a] { run_rm(*a); });
  }
}

}  // namespace quadmotion::cli
