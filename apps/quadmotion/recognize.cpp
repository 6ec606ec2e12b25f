// `quadmotion recognize DB --input FILE|TRIAL` and `quadmotion recognize DB --stream`:
// per-frame class (gait) recognition by kNN or LNG voting against a labelled database.
// JSON (--json): {"method", "classes", "frames": [{frame, label, votes: {class: count},
// paths}], "summary": {class: fraction of frames}}. The stream writes one JSON line per
// input line, flushed at once: {line, input_frame, frame, label, votes, paths}, or
// {line, error} for a bad line (the stream goes on). See docs/recognition.md.
// From 2D (`--input2d FILE | --from-trial T --az A --el E`, docs/multiview.md): the same voting
// over the multi-view 2D index of DB; the same JSON.
#include <fmt/format.h>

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
#include "quadmotion/io.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion::cli {
namespace {

struct RecognizeArgs {
  std::string db, input, markerset, method = "lng", features = "vel", exclude, unit;
  bool stream = false, json = false;
  int k = 256, window = 10, s_max = 3, min_votes = 1;
  double fps = 30.0, stream_fps = 120.0, margin = 0.0;
  double gate_quantile = recognition::RecognizerOptions{}.gate_quantile, radius = 0.0, path_radius = 0.0;
  Input2DArgs in2d;  // --input2d FILE | --from-trial T: recognition from 2D
};

recognition::RecognizerOptions recognizer_options(const RecognizeArgs& a) {
  recognition::RecognizerOptions o;
  o.k = a.k;
  o.window = a.window;
  o.s_max = a.s_max;
  o.min_votes = a.min_votes;
  o.margin = a.margin;
  o.gate_quantile = a.gate_quantile;
  o.radius = a.radius;
  o.path_radius = a.path_radius;
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("recognize: " + error);
  return o;
}

// Calibration trials: as evaluate() by default (every third trial of each subject, session, class).
const int kGateStride = recognition::EvalOptions{}.gate_stride;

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

// Consecutive frames with the same decision, for people.
void print_segments(const recognition::RecognitionResult& r, recognition::Method m) {
  fmt::print("{:>7}  {:>7}  {:<10}  {:>9}\n", "first", "last", "label", "mean paths");
  size_t i = 0;
  while (i < r.frames.size()) {
    const int label = r.frames[i].votes(m).label;
    size_t j = i;
    double voters = 0;
    while (j < r.frames.size() && r.frames[j].votes(m).label == label)
      voters += r.frames[j++].votes(m).voters;
    fmt::print("{:>7}  {:>7}  {:<10}  {:>9.1f}\n", r.frames[i].frame, r.frames[j - 1].frame,
               label < 0 ? "unknown" : r.classes[static_cast<size_t>(label)],
               voters / static_cast<double>(j - i));
    i = j;
  }
  fmt::print("summary:");
  for (const auto& [name, v] : r.summary(m)) fmt::print("  {} {:.1f}%", name, 100 * v);
  fmt::print("\n");
}

void run_stream(const RecognizeArgs& a, const Database& db, const features::FeatureDatabase& fdb,
                const index::KnnIndex& index, const recognition::ClassMap& classes,
                const recognition::RecognizerOptions& ro, recognition::Method method) {
  std::string set_name = a.markerset;
  if (set_name.empty()) set_name = db.trials().front().markerset;
  const MarkerSet set = resolve_markerset(set_name);
  recognition::StreamFeatures feeder(set, features::parse_feature_set(a.features), a.stream_fps, a.fps);
  recognition::Recognizer rec(fdb, index, classes, ro);
  std::string line;
  std::vector<float> values, mapped(static_cast<size_t>(feeder.columns()));
  std::vector<int> column_of;
  int64_t line_no = 0;
  nlohmann::json last;  // the latest frame's decision, repeated until the next feature frame
  while (std::getline(std::cin, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    if (line_no == 1 && recognition::parse_stream_header(line, feeder.marker_names(), column_of)) continue;
    std::string error;
    bool ok;
    if (column_of.empty()) {
      ok = recognition::parse_stream_line(line, feeder.columns(), values, &error);
      if (ok) mapped = values;
    } else {
      // A header told where the columns are: take those fields, ignore the rest.
      ok = recognition::parse_stream_line(line, -1, values, &error);
      const int fields = static_cast<int>(values.size());
      if (ok)
        for (size_t i = 0; i < column_of.size(); ++i) {
          if (column_of[i] >= fields) {
            ok = false;
            error = "expected at least " + std::to_string(column_of[i] + 1) + " fields, found " +
                    std::to_string(fields);
            break;
          }
          mapped[i] = values[static_cast<size_t>(column_of[i])];
        }
    }
    bool fresh = false;
    if (!ok) {
      nlohmann::json e = {{"line", line_no}, {"error", "line " + std::to_string(line_no) + ": " + error}};
      std::fprintf(stdout, "%s\n", e.dump().c_str());
      std::fflush(stdout);
      std::fprintf(stderr, "quadmotion: <stdin>: line %lld: %s\n", static_cast<long long>(line_no),
                   error.c_str());
      // The frame is there but unusable: its time passes with every marker missing.
      std::fill(mapped.begin(), mapped.end(), kMissing);
    }
    feeder.add(mapped, [&](const float* feature) {
      const recognition::FrameResult& r = rec.push(feature);
      last = nlohmann::json::parse(recognition::frame_json(r, classes, method));
      fresh = true;
    });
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
  const Input2DQuery q = load_input2d(in, db, mv, "recognize");
  const index::RowRanges excluded = retrieval::excluded_rows(mv.entries(), q.exclude, q.who);
  const double scale = q.scale > 0 ? q.scale : reconstruction::estimate_scale(mv, q.input, 3, &excluded);
  const features::FeatureMatrix query = reconstruction::features_2d(q.input, scale);
  const recognition::ClassMap classes = recognition::class_map(mv.entries());
  const recognition::RecognitionResult result =
      recognition::recognize(mv.entries(), mv.index(), classes, query, ro, excluded);
  if (a.json) {
    fmt::print("{}\n", result.to_json(method));
    return;
  }
  for (const auto& w : q.input.warnings) fmt::print(stderr, "quadmotion: warning: {}\n", w);
  fmt::print(
      "{} voting from 2D (k = {}, w = {}, {} views x {} frames at {:g} Hz, scale {:.4g} mm per unit): {} "
      "frames "
      "of {} ({} with all five points)\n",
      method == recognition::Method::kKnn ? "kNN" : "LNG", ro.k, ro.window, mv.grid().size(),
      mv.poses().points.rows(), a.fps, scale, result.frames.size(), q.input.source, query.num_valid());
  print_segments(result, method);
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
  const index::KnnIndex index(fdb.values.data(), fdb.rows(), fdb.dim());
  if (a.stream) {
    set_gate(ro, fdb, index, classes, retrieval::Exclude::kNone, {});
    run_stream(a, db, fdb, index, classes, ro, method);
    return;
  }

  // A trial of the database (unless a file of that name exists), else a motion file.
  features::FeatureMatrix query;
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
    if (!std::filesystem::exists(a.input))
      throw InvalidArgument("recognize: --input '" + a.input + "' is neither a file nor a trial of " + a.db);
    io::ReadOptions ro;
    if (!a.unit.empty()) ro.unit_mm = io::parse_length_unit(a.unit);
    const Motion motion = io::read_motion(a.input, ro);
    std::string set_name = a.markerset;
    if (set_name.empty()) {
      auto detected = detect_markerset(motion.markers);
      if (!detected)
        throw InvalidArgument("recognize: cannot tell the marker set of " + a.input + "; give --markerset");
      set_name = detected->name;
    }
    query = features::query_features(motion, resolve_markerset(set_name), fo);
    who = {-1, motion.meta.session, motion.meta.subject};
  }
  if (!a.exclude.empty()) exclude = retrieval::parse_exclude(a.exclude);
  const index::RowRanges excluded = retrieval::excluded_rows(fdb, exclude, who);
  set_gate(ro, fdb, index, classes, exclude, excluded);
  const recognition::RecognitionResult result =
      recognition::recognize(fdb, index, classes, query, ro, excluded);
  if (a.json) {
    fmt::print("{}\n", result.to_json(method));
    return;
  }
  fmt::print("{} voting (k = {}, w = {}, {} features at {:g} Hz, {}): {} frames of {}\n",
             method == recognition::Method::kKnn ? "kNN" : "LNG", ro.k, ro.window, a.features, a.fps,
             ro.radius > 0 || ro.path_radius > 0
                 ? fmt::format("gate radius {:.4g}, path radius {:.4g}", ro.radius,
                               ro.path_radius > 0 ? ro.path_radius : ro.radius)
                 : std::string("no distance gate"),
             result.frames.size(), a.input);
  print_segments(result, method);
}

}  // namespace

void add_recognize_command(CLI::App& app) {
  auto args = std::make_shared<RecognizeArgs>();
  CLI::App* cmd =
      app.add_subcommand("recognize", "Recognise the class (gait) of every frame by kNN or LNG voting");
  cmd->add_option("db", args->db, "labelled database file (the trials' labels are the classes)")->required();
  cmd->add_option("--input", args->input, "motion file, or a trial name or id of the database");
  cmd->add_option("--unit", args->unit, "length unit of an --input file that states none (BVH, dog joints, CSV): mm|cm|m");
  cmd->add_flag("--stream", args->stream,
                "read frames as CSV lines on stdin (the marker set's markers, x y z each, mm) and write one "
                "JSON line per frame");
  cmd->add_option("--markerset", args->markerset, "marker set of the input (default: the database's)");
  cmd->add_option("--method", args->method, "knn or lng")->capture_default_str();
  cmd->add_option("--k", args->k, "neighbours per frame")->capture_default_str();
  cmd->add_option("--window", args->window, "LNG window w in feature frames (>= 1)")->capture_default_str();
  cmd->add_option("--s-max", args->s_max, "LNG: largest database step per query frame")
      ->capture_default_str();
  cmd->add_option("--fps", args->fps, "feature rate in Hz (database and query are resampled to it)")
      ->capture_default_str();
  cmd->add_option("--stream-fps", args->stream_fps, "rate of the lines on stdin with --stream, Hz")
      ->capture_default_str();
  cmd->add_option("--features", args->features, "pos, vel, acc or posvel (vel: see docs/recognition.md)")
      ->capture_default_str();
  cmd->add_option("--min-votes", args->min_votes, "fewer votes than this: unknown")->capture_default_str();
  cmd->add_option("--margin", args->margin,
                  "unknown when the best class leads by less than this fraction of the votes")
      ->capture_default_str();
  cmd->add_option("--gate-quantile", args->gate_quantile,
                  "distance gate: quantile of the database's own leave-one-subject-out nearest-neighbour "
                  "distances and cheapest LNG path costs beyond which neighbours and paths do not vote (0 = "
                  "off; no gate either when the database has one subject and one session)")
      ->capture_default_str();
  cmd->add_option("--radius", args->radius,
                  "fixed gate radius for kNN neighbours (and LNG paths unless --path-radius) in feature "
                  "units instead (0 = calibrate)")
      ->capture_default_str();
  cmd->add_option("--path-radius", args->path_radius, "fixed gate radius for LNG path costs (0 = --radius)")
      ->capture_default_str();
  cmd->add_option(
      "--exclude", args->exclude,
      "rows the query must not find: none, same-trial, same-session, same-subject (default: same-trial "
      "for a database trial, none for a file)");
  add_input2d_options(cmd, args->in2d, /*common=*/false);
  cmd->add_flag("--json", args->json, "JSON output (frames with votes, and the summary)");
  cmd->callback([args] { run_recognize(*args); });
}

}  // namespace quadmotion::cli
