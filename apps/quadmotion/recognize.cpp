// `quadmotion recognize DB --input FILE|TRIAL` and `quadmotion recognize DB --stream`:
// per-frame class (gait) recognition by kNN or LNG voting against a labelled database.
// JSON (--json): {"method", "classes", "frames": [{frame, label, votes: {class: count},
// paths}], "summary": {class: fraction of frames}}. The stream writes one JSON line per
// input line, flushed at once: {line, input_frame, frame, label, votes, paths}, or
// {line, error} for a bad line (the stream goes on). See docs/recognition.md.
// From 2D (`--input2d FILE | --from-trial T --az A --el E`, docs/multiview.md): the same voting
// over the multi-view 2D index of DB; the same JSON.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "input2d_args.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/recognition.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/segments.hpp"
#include "recognition2d_args.hpp"
#include "recognizer_args.hpp"

namespace quadmotion::cli {
namespace {

struct RecognizeArgs {
  std::string db, input, markerset, method = "lng", features = "vel", exclude, unit;
  std::string segments_out, frames_csv;  // --segments FILE (.csv or .json), --csv FILE
  recognition::SegmentOptions segments;
  bool stream = false, json = false, zero_step_given = false;
  recognition::RecognizerOptions recognizer;
  double fps = 30.0, stream_fps = 0.0;  // stream_fps 0: from the Time column, else 120 with a warning
  Input2DArgs in2d;                     // --input2d FILE | --from-trial T: recognition from 2D
  Robust2DArgs robust2d;
};

recognition::RecognizerOptions recognizer_options(const RecognizeArgs& a) {
  std::string error;
  if (!a.recognizer.IsValid(&error)) throw InvalidArgument("recognize: " + error);
  return a.recognizer;
}

// Calibration trials: as evaluate() by default (every third trial of each subject, session, class).
const int kGateStride = eval::RecognitionOptions{}.gate_stride;

// The distance gate (docs/recognition.md): a fixed --radius / --path-radius, else both radii
// calibrated on the database without the rows the query may not see, leaving out each
// calibration trial's subject (a new recording is a new animal), or its session when the
// database has one subject; no gate when neither has two.

void set_gate(recognition::RecognizerOptions& o, const features::FeatureDatabase& fdb,
              const index::KnnIndex& index, const recognition::ClassMap& classes, retrieval::Exclude exclude,
              const index::RowRanges& excluded) {
  if (o.radius > 0 || o.path_radius > 0 || o.gate_quantile == 0) return;
  const retrieval::Exclude by =
      exclude == retrieval::Exclude::kSameSession ? exclude : retrieval::Exclude::kSameSubject;
  recognition::GateRadii g =
      recognition::calibrate_gate(fdb, index, classes, o, by, o.gate_quantile, excluded, kGateStride, 0);
  if (g.empty() && by == retrieval::Exclude::kSameSubject)
    g = recognition::calibrate_gate(fdb, index, classes, o, retrieval::Exclude::kSameSession, o.gate_quantile,
                                    excluded, kGateStride, 0);
  o.radius = g.radius;
  o.path_radius = g.path_radius;
}

// The rate taken for a stream without --stream-fps and without a Time column (a warning says so).
constexpr double kAssumedStreamFps = 120.0;

// The Time column of a stream: checks that stamps increase, and compares the rate they give
// (over the first kRateLines stamps) with --stream-fps once, warning when they disagree.
struct StreamClock {
  static constexpr int kRateLines = 10;
  explicit StreamClock(double given) : given_fps(given) {}
  // Takes the stamp of a parsed line; false (with the reason) when it is missing or does not increase.
  bool stamp(const std::vector<float>& values, int column, std::string* error) {
    time_error = false;
    const double t = column < static_cast<int>(values.size()) ? values[static_cast<size_t>(column)] : NAN;
    if (!std::isfinite(t)) {
      *error = fmt::format("field {} (time, seconds) is empty or not a number", column + 1);
      return time_error = true, false;
    }
    if (count > 0 && !(t > last)) {
      *error = fmt::format("time {:g} s does not increase (previous line: {:g} s)", t, last);
      return time_error = true, false;
    }
    if (count == 0) first = t;
    last = t;
    if (++count == kRateLines) check();
    return true;
  }
  // The rate of the stamps seen so far, 0 with fewer than two.
  double rate() const { return count >= 2 ? static_cast<double>(count - 1) / (last - first) : 0.0; }
  void finish() {
    if (count < kRateLines) check();
  }
  void check() {
    const double r = rate();
    if (given_fps > 0 && r > 0 && std::abs(r - given_fps) > 0.01 * given_fps)
      std::fprintf(stderr,
                   "quadmotion: warning: <stdin>: the Time column gives %.4g fps, --stream-fps is %g; "
                   "--stream-fps wins\n",
                   r, given_fps);
  }
  double given_fps = 0, first = 0, last = 0;
  int64_t count = 0;
  bool time_error = false;
};

// The labelled segments (segments.hpp) of a result, for people: first and last frame,
// label, confidence and the mean number of voters; then the per-frame summary.
void print_segments(const recognition::RecognitionResult& r,
                    const std::vector<recognition::Segment>& segments, recognition::Method m) {
  fmt::print("{:>7}  {:>7}  {:<10}  {:>10}  {:>10}\n", "first", "last", "label", "confidence", "mean paths");
  for (const auto& s : segments) {
    double voters = 0;
    for (int64_t f = s.first; f <= s.last; ++f) voters += r.frames[static_cast<size_t>(f)].votes(m).voters;
    fmt::print("{:>7}  {:>7}  {:<10}  {:>10.2f}  {:>10.1f}\n", s.first, s.last,
               s.label < 0 ? "unknown" : r.classes[static_cast<size_t>(s.label)], s.confidence,
               voters / static_cast<double>(s.frames()));
  }
  fmt::print("summary (per frame):");
  for (const auto& [name, v] : r.summary(m)) fmt::print("  {} {:.1f}%", name, 100 * v);
  fmt::print("\n");
}

// Writes `text` to `path` through a temporary file in the same folder (no half-written file).
void write_file(const std::string& path, const std::string& text) {
  const std::filesystem::path target(path);
  if (target.has_parent_path() && !std::filesystem::is_directory(target.parent_path()))
    throw InvalidArgument("recognize: cannot write " + path + ": folder " + target.parent_path().string() +
                          " does not exist");
  const std::string tmp = path + ".tmp";
  {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw InvalidArgument("recognize: cannot write " + path);
    const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (std::fclose(f) != 0 || !ok) {
      std::filesystem::remove(tmp);
      throw InvalidArgument("recognize: cannot write " + path);
    }
  }
  std::filesystem::rename(tmp, path);
}

// Per-frame labels as CSV: frame,label,valid,paths,<votes per class>.
std::string frames_csv(const recognition::RecognitionResult& r, recognition::Method m) {
  std::string out = "frame,label,valid,paths";
  for (const auto& c : r.classes) out += ",votes_" + c;
  out += "\n";
  for (const auto& f : r.frames) {
    const auto& v = f.votes(m);
    out +=
        fmt::format("{},{},{},{}", f.frame, v.label < 0 ? "unknown" : r.classes[static_cast<size_t>(v.label)],
                    f.valid ? 1 : 0, v.voters);
    for (size_t c = 0; c < r.classes.size(); ++c)
      out += fmt::format(",{}", c < v.counts.size() ? v.counts[c] : 0);
    out += "\n";
  }
  return out;
}

// What every output of a run records: the settings it ran with.
nlohmann::json settings_json(const RecognizeArgs& a, const recognition::RecognizerOptions& ro,
                             retrieval::Exclude exclude, const std::string& excluded_trial) {
  nlohmann::json j;
  j["k"] = ro.k;
  j["window"] = ro.graph.window;
  j["s_max"] = ro.graph.s_max;
  j["allow_zero_step"] = ro.graph.allow_zero_step;
  j["path_fraction"] = ro.path_fraction;
  j["max_warp"] = ro.max_warp;
  j["features"] = a.features;
  j["fps"] = a.fps;
  j["min_votes"] = ro.min_votes;
  j["margin"] = ro.margin;
  j["gate"] = {{"quantile", ro.gate_quantile},
               {"novel_quantile", ro.gate_novel_quantile},
               {"mix", ro.gate_mix},
               {"radius", ro.radius},
               {"path_radius", ro.path_radius > 0 ? ro.path_radius : ro.radius}};
  j["exclude"] = retrieval::exclude_name(exclude);
  if (!excluded_trial.empty()) j["excluded_trial"] = excluded_trial;
  j["min_segment_seconds"] = a.segments.min_segment_seconds;
  return j;
}

// The outputs of an offline run: --json on stdout (frames, summary, segments, settings),
// --segments FILE, --csv FILE, else the table for people.
void emit(const RecognizeArgs& a, const recognition::RecognitionResult& result, recognition::Method method,
          const nlohmann::json& settings, const std::string& heading) {
  const auto segments = recognition::segment_votes(
      result.frames, method, static_cast<int>(result.classes.size()), a.fps, a.segments);
  if (!a.segments_out.empty()) {
    const bool json = std::filesystem::path(a.segments_out).extension() == ".json";
    write_file(
        a.segments_out,
        json ? nlohmann::json::parse(recognition::segments_json(segments, result.classes)).dump(2) + "\n"
             : recognition::segments_csv(segments, result.classes));
  }
  if (!a.frames_csv.empty()) write_file(a.frames_csv, frames_csv(result, method));
  if (a.json) {
    nlohmann::json j = nlohmann::json::parse(result.to_json(method));
    j["segments"] = nlohmann::json::parse(recognition::segments_json(segments, result.classes));
    j["settings"] = settings;
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("{}\n", heading);
  print_segments(result, segments, method);
}

// One data line of the stream into `mapped` (the marker columns in the set's order): all of
// its numbers, or with a header (`column_of`) the fields it named, and the line's time stamp
// when the header has a time column. False with `error` set when the line is unusable.
bool read_stream_line(const std::string& line, int columns, const std::vector<int>& column_of, int time_col,
                      StreamClock& clock, std::vector<float>& values, std::vector<float>& mapped,
                      std::string* error) {
  if (column_of.empty()) {
    const bool ok = recognition::parse_stream_line(line, columns, values, error);
    if (ok) mapped = values;
    return ok;
  }
  // A header told where the columns are: take those fields, ignore the rest.
  bool ok = recognition::parse_stream_line(line, -1, values, error);
  const int fields = static_cast<int>(values.size());
  if (ok)
    for (size_t i = 0; i < column_of.size(); ++i) {
      if (column_of[i] >= fields) {
        ok = false;
        *error = "expected at least " + std::to_string(column_of[i] + 1) + " fields, found " +
                 std::to_string(fields);
        break;
      }
      mapped[i] = values[static_cast<size_t>(column_of[i])];
    }
  clock.time_error = false;
  if (ok && time_col >= 0) ok = clock.stamp(values, time_col, error);
  return ok;
}

// A bad stream line: one JSON line on stdout (the stream goes on) and the same on stderr.
void report_stream_error(int64_t line_no, const std::string& error) {
  nlohmann::json e = {{"line", line_no}, {"error", "line " + std::to_string(line_no) + ": " + error}};
  std::fprintf(stdout, "%s\n", e.dump().c_str());
  std::fflush(stdout);
  std::fprintf(stderr, "quadmotion: <stdin>: line %lld: %s\n", static_cast<long long>(line_no),
               error.c_str());
}

void run_stream(const RecognizeArgs& a, const Database& db, const features::FeatureDatabase& fdb,
                const index::KnnIndex& index, const recognition::ClassMap& classes,
                const recognition::RecognizerOptions& ro, recognition::Method method) {
  std::string set_name = a.markerset;
  if (set_name.empty()) set_name = db.trials().front().markerset;
  const MarkerSet set = resolve_markerset(set_name);
  if (a.stream_fps < 0 || !std::isfinite(a.stream_fps))
    throw InvalidArgument(fmt::format("recognize: --stream-fps must be > 0, found {:g}", a.stream_fps));
  // The stream's rate: --stream-fps when given (it wins over a Time column, with a warning
  // when they disagree), else the Time column's stamps, else kAssumedStreamFps with a warning.
  const bool fps_given = a.stream_fps > 0;
  recognition::StreamFeatures feeder(set, features::parse_feature_set(a.features),
                                     fps_given ? a.stream_fps : kAssumedStreamFps, a.fps);
  StreamClock clock(fps_given ? a.stream_fps : 0.0);
  recognition::Recognizer rec(fdb, index, classes, ro);
  std::string line;
  std::vector<float> values, mapped(static_cast<size_t>(feeder.columns()));
  std::vector<int> column_of;
  int time_col = -1;
  int64_t line_no = 0;
  bool first_data = true;
  nlohmann::json last;  // the latest frame's decision, repeated until the next feature frame
  while (std::getline(std::cin, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    if (line_no == 1 && recognition::parse_stream_header(line, feeder.marker_names(), column_of)) {
      time_col = recognition::stream_time_column(line);
      continue;
    }
    if (first_data && !fps_given && time_col < 0)
      std::fprintf(
          stderr,
          "quadmotion: warning: <stdin>: the stream states no rate (no Time column in a header line) "
          "and --stream-fps is not given; %g fps assumed, set it with --stream-fps\n",
          kAssumedStreamFps);
    first_data = false;
    std::string error;
    const bool ok =
        read_stream_line(line, feeder.columns(), column_of, time_col, clock, values, mapped, &error);
    bool fresh = false;
    if (!ok) {
      report_stream_error(line_no, error);
      // The frame is there but unusable: its time passes with every marker missing.
      std::fill(mapped.begin(), mapped.end(), kMissing);
    }
    // Without a usable stamp the frame's time is unknown: it is left out, not counted as a gap.
    const bool stamped = time_col >= 0 && !fps_given;
    if (!ok && (clock.time_error || stamped)) continue;
    const auto emit = [&](const float* feature) {
      const recognition::FrameResult& r = rec.push(feature);
      last = nlohmann::json::parse(recognition::frame_json(r, classes, method));
      fresh = true;
    };
    if (stamped)
      feeder.add_at(clock.last, mapped, emit);
    else
      feeder.add(mapped, emit);
    if (!ok) continue;
    nlohmann::json out = last.is_null() ? nlohmann::json{{"frame", -1},
                                                         {"label", "unknown"},
                                                         {"votes", nlohmann::json::object()},
                                                         {"paths", 0}}
                                        : last;
    out["line"] = line_no;
    out["input_frame"] = feeder.input_frames() - 1;
    out["new"] = fresh;
    std::fprintf(stdout, "%s\n", out.dump().c_str());
    std::fflush(stdout);
  }
  clock.finish();
}

// Recognition from 2D: kNN / LNG voting over the multi-view index's entries.
void run_recognize_2d(const RecognizeArgs& a, recognition::Method method,
                      const recognition::RecognizerOptions& ro) {
  if (a.stream || !a.input.empty())
    throw InvalidArgument("recognize: --input2d/--from-trial cannot be combined with --input or --stream");
  Input2DArgs in = a.in2d;
  in.fps = a.fps;
  in.markerset = a.markerset;
  in.exclude = a.exclude;
  const Database db = Database::open(a.db, /*read_only=*/true);
  if (db.trials().empty()) throw InvalidArgument("recognize: database " + a.db + " has no trials");
  Progress progress("multi-view index", static_cast<int64_t>(db.trials().size()));
  const reconstruction::MultiViewIndex mv =
      reconstruction::MultiViewIndex::build(db, multiview_options(in), &progress);
  // Votes follow LNG paths at the index rate, so a file's track is resampled to it.
  const Input2DQuery q = load_input2d(in, db, mv, "recognize", mv.options().fps);
  const index::RowRanges excluded = retrieval::excluded_rows(mv.entries(), q.exclude, q.who);
  reconstruction::Recognition2DOptions o = robust2d_options(a.robust2d);
  o.recognizer = ro;
  o.recognizer.max_warp = 0;  // 2D votes have no time-warp bound (recognize_2d)
  // 2D input has its own default for zero steps (recognizer_2d_defaults); --zero-step sets it.
  if (!a.zero_step_given)
    o.recognizer.graph.allow_zero_step = reconstruction::recognizer_2d_defaults().graph.allow_zero_step;
  o.min_likelihood = in.likelihood;
  o.scale = q.scale;
  // Robust recognition (docs/recognition2d.md); throws a one-line error naming the file when
  // the input has no usable frame.
  const reconstruction::Recognition2DResult r = reconstruction::recognize_2d(mv, q.input, o, excluded);
  // The input's warnings (rate, frames without enough points) after the recognition, so that a
  // refused track gives its one line only; with --json too (they go to stderr).
  for (const auto& w : q.input.warnings) fmt::print(stderr, "quadmotion: warning: {}\n", w);
  nlohmann::json settings = settings_json(a, o.recognizer, q.exclude, "");
  if (q.file_fps > 0) settings["input_fps"] = q.file_fps;
  settings["scale_mm_per_unit"] = r.scale;
  settings["min_likelihood"] = o.min_likelihood;
  settings["smooth_seconds"] = o.smooth_seconds;
  emit(a, r.result, method, settings,
       fmt::format(
           "{} voting from 2D (k = {}, w = {}, {} views x {} frames at {:g} Hz; input {:g} fps, scale {:.4g} "
           "mm "
           "per unit, size trend {:+.3f}/s): {} frames of {} ({} usable: at least {} of the five points at "
           "likelihood >= {:g}; {} with all five; {} leg-pair labels exchanged by the swap repair; {} frames "
           "matched best through a left/right swap), smoothed over {:g} s",
           recognition::method_info(method).title, ro.k, ro.graph.window, mv.grid().size(),
           mv.poses().points.rows(), a.fps, q.input.fps, r.scale, r.size_trend_per_s, r.result.frames.size(),
           q.input.source, r.usable, o.min_points, o.min_likelihood, r.complete, r.unswapped, r.swapped,
           o.smooth_seconds));
}

// The trial of `fdb` that the file `path` is: the trial whose name is the file's stem or
// whose source is the file, else the trial whose first feature rows equal the file's (the
// same recording imported under another name). -1 when none is.
int same_trial(const Database& db, const features::FeatureDatabase& fdb, const std::string& path,
               const features::FeatureMatrix& query) {
  const std::filesystem::path p(path);
  std::error_code ec;
  const auto canonical = std::filesystem::weakly_canonical(p, ec);
  for (size_t ti = 0; ti < fdb.trials.size(); ++ti) {
    const auto& t = fdb.trials[ti];
    if (t.name == p.stem().string()) return static_cast<int>(ti);
    const std::string source = db.trial(t.id).source;
    if (!source.empty()) {
      const std::filesystem::path sp(source);
      if (sp.filename() == p.filename() &&
          (std::filesystem::weakly_canonical(sp, ec) == canonical || sp.is_relative()))
        return static_cast<int>(ti);
    }
  }
  // By content: the first ten valid query frames equal the same frames of one trial to 1%
  // (RMS difference over RMS value): the same recording read through another reader (a BVH
  // file and its joint-position export) differs by far less, another recording by far more.
  const int dim = query.dim();
  for (size_t ti = 0; ti < fdb.trials.size(); ++ti) {
    double diff = 0, norm = 0;
    int64_t checked = 0;
    for (int64_t f = 0; f < query.frames && checked < 10; ++f) {
      const int64_t r = fdb.row_of(static_cast<int>(ti), f);
      if (r < 0 || std::isnan(query.row(f)[0])) continue;
      for (int d = 0; d < dim; ++d) {
        const double x = query.row(f)[d], y = fdb.row(r)[d];
        diff += (x - y) * (x - y);
        norm += y * y;
      }
      ++checked;
    }
    if (checked == 10 && norm > 0 && diff <= 1e-4 * norm) return static_cast<int>(ti);
  }
  return -1;
}

// The query of `--input FILE`: the motion read (rate and unit from the options), its marker
// set given or detected, its features; the file's session and subject, or with --exclude
// same-trial the database trial that the file is (by name, source file or content).
struct FileQuery {
  features::FeatureMatrix features;
  retrieval::QueryIdentity who;
  std::string excluded_trial;
};

FileQuery file_query(const RecognizeArgs& a, const Database& db, const features::FeatureDatabase& fdb,
                     const features::FeatureOptions& fo) {
  FileQuery out;
  if (!std::filesystem::exists(a.input))
    throw InvalidArgument("recognize: --input '" + a.input + "' is neither a file nor a trial of " + a.db);
  if (!(a.in2d.input_fps >= 0) || !std::isfinite(a.in2d.input_fps))
    throw InvalidArgument(fmt::format("recognize: --input-fps must be > 0, found {:g}", a.in2d.input_fps));
  io::ReadOptions rd;
  rd.fps = a.in2d.input_fps;
  if (!a.unit.empty()) rd.unit_mm = io::parse_length_unit(a.unit);
  io::Warnings warnings;
  const Motion motion = io::read_motion(a.input, rd, &warnings);
  for (const auto& w : warnings) fmt::print(stderr, "quadmotion: warning: {}\n", w);
  std::string set_name = a.markerset;
  if (set_name.empty()) {
    auto detected = detect_markerset(motion.markers);
    if (!detected)
      throw InvalidArgument("recognize: cannot tell the marker set of " + a.input + "; give --markerset");
    set_name = detected->name;
  }
  out.features = features::query_features(motion, resolve_markerset(set_name), fo);
  out.who = {-1, motion.meta.session, motion.meta.subject};
  // --exclude same-trial on a file: the database trial that the file is, by name or content.
  if (!a.exclude.empty() && retrieval::parse_exclude(a.exclude) == retrieval::Exclude::kSameTrial) {
    const int same = same_trial(db, fdb, a.input, out.features);
    if (same < 0)
      fmt::print(stderr,
                 "quadmotion: warning: --exclude same-trial: no trial of {} is {} (by name, source file or "
                 "content); nothing excluded\n",
                 a.db, a.input);
    else {
      out.who = retrieval::identity_of(fdb, same);
      out.excluded_trial = fdb.trials[static_cast<size_t>(same)].name;
    }
  }
  return out;
}

void run_recognize(const RecognizeArgs& a) {
  const recognition::Method method = recognition::parse_method(a.method);
  recognition::RecognizerOptions ro = recognizer_options(a);
  if (!a.in2d.input2d.empty() || !a.in2d.from_trial.empty()) {
    if (!(a.fps > 0))
      throw InvalidArgument("recognize: --fps must be > 0, found " + fmt::format("{:g}", a.fps));
    run_recognize_2d(a, method, ro);
    return;
  }
  if (a.stream == !a.input.empty())
    throw InvalidArgument("recognize: give exactly one of --input FILE|TRIAL and --stream");
  if (!(a.fps > 0))
    throw InvalidArgument("recognize: --fps must be > 0, found " + fmt::format("{:g}", a.fps));
  Database db = Database::open(a.db, /*read_only=*/true);
  if (db.trials().empty()) throw InvalidArgument("recognize: database " + a.db + " has no trials");
  features::FeatureOptions fo;
  fo.set = features::parse_feature_set(a.features);
  fo.fps = a.fps;
  fo.markerset = a.markerset;
  const features::FeatureDatabase fdb = features::build_feature_database(db, fo);
  const recognition::ClassMap classes = recognition::class_map(fdb);
  const index::KnnIndex index(fdb.values().data(), fdb.rows(), fdb.dim());
  if (a.stream) {
    set_gate(ro, fdb, index, classes, retrieval::Exclude::kNone, {});
    run_stream(a, db, fdb, index, classes, ro, method);
    return;
  }

  // A trial of the database (unless a file of that name exists), else a motion file.
  features::FeatureMatrix query;
  std::string excluded_trial;
  retrieval::QueryIdentity who;
  retrieval::Exclude exclude = retrieval::Exclude::kNone;
  const int ti = std::filesystem::exists(a.input) ? -1 : fdb.find_trial(a.input);
  if (ti >= 0) {
    const auto& t = fdb.trials[static_cast<size_t>(ti)];
    const Motion motion = db.load(t.id);
    const MarkerSet set = resolve_markerset(a.markerset.empty() ? db.trial(t.id).markerset : a.markerset);
    query = features::query_features(motion, set, fo);
    who = retrieval::identity_of(fdb, ti);
    exclude = retrieval::Exclude::kSameTrial;  // a trial never finds itself
  } else {
    FileQuery file = file_query(a, db, fdb, fo);
    query = std::move(file.features);
    who = file.who;
    excluded_trial = file.excluded_trial;
  }
  if (!a.exclude.empty()) exclude = retrieval::parse_exclude(a.exclude);
  if (ti >= 0) excluded_trial = fdb.trials[static_cast<size_t>(ti)].name;
  const index::RowRanges excluded = retrieval::excluded_rows(fdb, exclude, who);
  set_gate(ro, fdb, index, classes, exclude, excluded);
  const recognition::RecognitionResult result =
      recognition::recognize(fdb, index, classes, query, ro, excluded);
  emit(a, result, method,
       settings_json(a, ro, exclude, exclude == retrieval::Exclude::kNone ? "" : excluded_trial),
       fmt::format("{} voting (k = {}, w = {}, {} features at {:g} Hz, {}): {} frames of {}",
                   recognition::method_info(method).title, ro.k, ro.graph.window, a.features, a.fps,
                   ro.radius > 0 || ro.path_radius > 0
                       ? fmt::format("gate radius {:.4g}, path radius {:.4g}", ro.radius,
                                     ro.path_radius > 0 ? ro.path_radius : ro.radius)
                       : std::string("no distance gate"),
                   result.frames.size(), a.input));
}

}  // namespace

void add_recognize_command(CLI::App& app) {
  auto args = std::make_shared<RecognizeArgs>();
  CLI::App* cmd =
      app.add_subcommand("recognize", "Recognise the class (gait) of every frame by kNN or LNG voting");
  cmd->add_option("db", args->db, "labelled database file (the trials' labels are the classes)")->required();
  cmd->add_option("--input", args->input, "motion file, or a trial name or id of the database");
  cmd->add_option("--unit", args->unit,
                  "length unit of an --input file that states none (BVH, dog joints, CSV): mm|cm|m");
  cmd->add_flag("--stream", args->stream,
                "read frames as CSV lines on stdin (the marker set's markers, x y z each, mm) and write one "
                "JSON line per frame");
  cmd->add_option("--markerset", args->markerset, "marker set of the input (default: the database's)");
  cmd->add_option("--method", args->method, "knn or lng")->capture_default_str();
  add_recognizer_options(cmd, args->recognizer);
  cmd->add_option("--fps", args->fps, "feature rate in Hz (database and query are resampled to it)")
      ->capture_default_str();
  cmd->add_option(
      "--stream-fps", args->stream_fps,
      "rate of the lines on stdin with --stream, Hz (default: from a header's Time column, else " +
          fmt::format("{:g}", kAssumedStreamFps) + " with a warning)");
  cmd->add_option("--features", args->features, "pos, vel, acc or posvel (vel: see docs/recognition.md)")
      ->capture_default_str();
  cmd->add_option(
      "--exclude", args->exclude,
      "rows the query must not find: none, same-trial, same-session, same-subject (default: same-trial "
      "for a database trial, none for a file)");
  args->in2d.likelihood = reconstruction::Recognition2DOptions{}.min_likelihood;
  add_input2d_options(cmd, args->in2d, /*common=*/false);
  add_robust2d_options(cmd, args->robust2d);
  cmd->add_option("--segments", args->segments_out,
                  "write the labelled segments (first, last, label, confidence) to FILE: .json or .csv");
  cmd->add_option("--min-segment", args->segments.min_segment_seconds,
                  "segments: shortest segment in seconds (shorter ones join a neighbour)")
      ->capture_default_str();
  cmd->add_option("--csv", args->frames_csv, "write the per-frame labels and votes to FILE (CSV)");
  cmd->add_flag("--json", args->json, "JSON output (frames with votes, the summary, segments and settings)");
  cmd->callback([args, cmd] {
    args->zero_step_given = cmd->get_option("--zero-step")->count() > 0;
    run_recognize(*args);
  });
}

}  // namespace quadmotion::cli
