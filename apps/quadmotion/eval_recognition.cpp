// `quadmotion eval recognition DB [--test DB2 | --split trial|session|subject]`: frame
// accuracy of kNN and LNG voting per class and group, the confusion matrix, the unknown
// rate (and with --drop-class the open-set rate), the paper's per-frame vote figures
// (figures 4 and 5) and recognition.json in --out. Keys: docs/recognition.md.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/report.hpp"
#include "recognizer_args.hpp"

namespace quadmotion::cli {
namespace {

struct EvalRecognitionArgs {
  std::string db, test, split = "trial", method = "knn,lng", out, features = "vel", markerset;
  std::vector<std::string> drop;
  int threads = 0;
  double fps = 30.0;
  recognition::EvalOptions eval;  // the recognizer's, the gate's and the segments' options, bound directly
  bool json = false, no_figures = false;
};

void run_eval_recognition(const EvalRecognitionArgs& a) {
  recognition::EvalOptions eo = a.eval;
  eo.methods = recognition::parse_methods(a.method);
  eo.drop_classes = a.drop;
  if (a.split == "trial")
    eo.exclude = a.test.empty() ? retrieval::Exclude::kSameTrial : retrieval::Exclude::kNone;
  else if (a.split == "session")
    eo.exclude = retrieval::Exclude::kSameSession;
  else if (a.split == "subject")
    eo.exclude = retrieval::Exclude::kSameSubject;
  else
    throw InvalidArgument("eval recognition: --split: expected trial, session or subject, found '" + a.split +
                          "'");
  std::string error;
  if (!eo.IsValid(&error)) throw InvalidArgument("eval recognition: " + error);
  if (!(a.fps > 0)) throw InvalidArgument("eval recognition: --fps must be > 0");

  features::FeatureOptions fo;
  fo.set = features::parse_feature_set(a.features);
  fo.fps = a.fps;
  fo.markerset = a.markerset;
  const Database db = Database::open(a.db, /*read_only=*/true);
  const features::FeatureDatabase fdb = features::build_feature_database(db, fo);
  const index::KnnIndex index(fdb.values().data(), fdb.rows(), fdb.dim());
  features::FeatureDatabase tdb;
  if (!a.test.empty()) {
    const Database test = Database::open(a.test, /*read_only=*/true);
    tdb = features::build_feature_database(test, fo);
  }
  int64_t total = 0;
  for (const auto& t : (a.test.empty() ? fdb : tdb).trials) total += t.frames;
  Progress progress("recognition", total);
  recognition::EvalResult result =
      recognition::evaluate(fdb, index, a.test.empty() ? nullptr : &tdb, eo, a.threads, &progress);
  progress.finish();

  if (!a.out.empty()) {
    std::filesystem::create_directories(a.out);
    if (!a.no_figures) recognition::write_figures(result, a.out);
    const auto path = std::filesystem::path(a.out) / "recognition.json";
    const auto tmp = path.string() + ".tmp";
    {
      std::ofstream f(tmp);
      f << result.to_json() << "\n";
      if (!f) throw Error("eval recognition: cannot write " + tmp);
    }
    std::filesystem::rename(tmp, path);
  }
  if (a.json) {
    fmt::print("{}\n", result.to_json());
    return;
  }
  for (const auto& table : result.tables()) fmt::print("{}\n", table.to_text());
  for (const auto& me : result.methods)
    fmt::print("{} frames labelled by segments (min {:g} s): {:.2f}% correct, {:.2f}% unknown\n",
               recognition::method_name(me.method), a.eval.segments.min_segment_seconds,
               100 * me.segments_known.accuracy(), 100 * me.segments_known.unknown_rate());
  if (!result.radius.empty()) {
    fmt::print(
        "distance gate (quantile {:g} of the database's own nearest-neighbour distances / cheapest path "
        "costs), radius / path radius per group:",
        result.recognizer.gate_quantile);
    for (const auto& [group, r] : result.radius)
      fmt::print(" {} {:.1f} / {:.1f};", group, result.knn_radius.at(group), r);
    fmt::print("\n");
  } else if (result.recognizer.radius > 0 || result.recognizer.path_radius > 0) {
    fmt::print("distance gate: fixed radius {:g}, path radius {:g}\n", result.recognizer.radius,
               result.recognizer.path_radius > 0 ? result.recognizer.path_radius : result.recognizer.radius);
  } else {
    fmt::print("no distance gate{}\n", result.recognizer.gate_quantile > 0
                                           ? " (the visible database has one subject and one session)"
                                           : "");
  }
  fmt::print("{} query trials, {} frames ({} without features) in {:.2f} s", result.query_trials,
             result.query_frames, result.invalid_frames, result.seconds);
  if (!a.out.empty()) fmt::print("; wrote {}/recognition.json and {} figures", a.out, result.figures.size());
  fmt::print("\n");
}

}  // namespace

void add_eval_recognition_command(CLI::App& eval) {
  auto args = std::make_shared<EvalRecognitionArgs>();
  CLI::App* cmd =
      eval.add_subcommand("recognition", "Frame accuracy of kNN and LNG voting, confusion matrix, figures");
  cmd->add_option("db", args->db, "labelled database (the trials' labels are the classes)")->required();
  cmd->add_option("--test", args->test,
                  "separate database of query trials (default: the database's own trials)");
  cmd->add_option(
         "--split", args->split,
         "what a query must not find: trial (its own trial), session or subject (all its session's or "
         "subject's trials); with --test only session and subject apply")
      ->capture_default_str();
  cmd->add_option("--method", args->method, "comma-separated methods: knn, lng")->capture_default_str();
  cmd->add_option(
      "--drop-class", args->drop,
      "leave this class out of the database (open set: its frames should come out unknown; repeatable)");
  add_recognizer_options(cmd, args->eval.recognizer);
  cmd->add_option("--gate-stride", args->eval.gate_stride,
                  "calibrate the gate on every n-th trial of each subject, session and class")
      ->capture_default_str();
  cmd->add_option("--min-segment", args->eval.segments.min_segment_seconds,
                  "segments: shortest segment in seconds (the segment scores in recognition.json)")
      ->capture_default_str();
  cmd->add_option("--fps", args->fps, "feature rate in Hz")->capture_default_str();
  cmd->add_option("--features", args->features, "pos, vel, acc or posvel")->capture_default_str();
  cmd->add_option("--markerset", args->markerset, "marker set for all trials (default: each trial's)");
  cmd->add_option("--figure-frames", args->eval.figure_frames, "frames in the vote figures (0 = whole query)")
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "query trials in parallel (0 = all cores)")
      ->capture_default_str();
  cmd->add_option("--out", args->out, "folder for recognition.json and the figures");
  cmd->add_flag("--no-figures", args->no_figures, "write recognition.json only");
  cmd->add_flag("--json", args->json, "print recognition.json instead of tables");
  cmd->callback([args] { run_eval_recognition(*args); });
}

}  // namespace quadmotion::cli
