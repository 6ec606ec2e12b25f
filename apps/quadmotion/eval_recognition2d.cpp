// `quadmotion eval recognition-2d DB [--test DB2 | --split trial|session|subject]
// [--views-az 60:10:120 --views-el 0:10:40] [--method knn,lng] [--out DIR] [--json]`:
// frame accuracy of kNN and LNG voting from synthetic 2D views of every labelled query trial
// over the multi-view 2D index of DB (paper 7.2). recognition2d.json in --out; keys in
// docs/multiview.md.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/recognition2d.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/report.hpp"
#include "recognition2d_args.hpp"

namespace quadmotion::cli {
namespace {

struct EvalRecognition2DArgs {
  std::string db, test, split = "trial", method = "knn,lng", out, views_az = "60:10:120",
                        views_el = "0:10:40", index_az = "0:10:350", index_el = "0:10:90", markerset;
  // The recognizer's k, window, s_max, min_votes, margin and zero steps are bound to the
  // library's options (their defaults are the struct's; zero steps off as for all 2D input).
  eval::Recognition2DEvalOptions o = [] {
    eval::Recognition2DEvalOptions d;
    d.recognition.recognizer.graph.allow_zero_step =
        reconstruction::recognizer_2d_defaults().graph.allow_zero_step;
    return d;
  }();
  int frames = 0, threads = 0;
  double fps = 30.0, noise = 0.0, likelihood = reconstruction::Recognition2DOptions{}.min_likelihood;
  std::string noise_model = "none", pipeline = "auto";
  uint64_t seed = 1;
  bool json = false;
  Robust2DArgs robust2d;
};

void run(const EvalRecognition2DArgs& a) {
  eval::Recognition2DEvalOptions o = a.o;
  o.recognition.methods = recognition::parse_methods(a.method);
  if (a.split == "trial")
    o.recognition.exclude = a.test.empty() ? retrieval::Exclude::kSameTrial : retrieval::Exclude::kNone;
  else if (a.split == "session")
    o.recognition.exclude = retrieval::Exclude::kSameSession;
  else if (a.split == "subject")
    o.recognition.exclude = retrieval::Exclude::kSameSubject;
  else
    throw InvalidArgument("eval recognition-2d: --split: expected trial, session or subject, found '" +
                          a.split + "'");
  o.views = reconstruction::ViewGrid::parse(a.views_az, a.views_el);
  o.index.grid = reconstruction::ViewGrid::parse(a.index_az, a.index_el);
  o.index.fps = a.fps;
  o.index.markerset = a.markerset;
  o.noise_mm = a.noise;
  o.frames_per_query = a.frames;
  o.threads = a.threads;
  if (a.noise_model == "dlc")
    o.dlc.enabled = true;
  else if (a.noise_model != "none")
    throw InvalidArgument("eval recognition-2d: --noise-model: expected none or dlc, found '" +
                          a.noise_model + "'");
  if (a.pipeline != "robust" && a.pipeline != "plain" && a.pipeline != "auto")
    throw InvalidArgument("eval recognition-2d: --pipeline: expected auto, robust or plain, found '" +
                          a.pipeline + "'");
  o.robust = a.pipeline == "robust" || (a.pipeline == "auto" && o.dlc.enabled);
  o.robust2d = robust2d_options(a.robust2d);
  o.robust2d.recognizer = o.recognition.recognizer;
  o.robust2d.min_likelihood = a.likelihood;
  o.seed = a.seed;
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("eval recognition-2d: " + error);
  const Database db = Database::open(a.db, /*read_only=*/true);
  std::unique_ptr<Database> test;
  if (!a.test.empty()) test = std::make_unique<Database>(Database::open(a.test, /*read_only=*/true));
  int64_t queries = 0;
  for (const auto& t : (test ? *test : db).trials()) queries += t.label.empty() ? 0 : 1;
  Progress progress("recognition-2d", queries * o.views.size());
  const eval::Recognition2DEvalResult r = eval::evaluate_recognition_2d(db, test.get(), o, &progress);
  progress.finish();
  if (!a.out.empty()) {
    std::filesystem::create_directories(a.out);
    const auto path = std::filesystem::path(a.out) / "recognition2d.json";
    const auto tmp = path.string() + ".tmp";
    {
      std::ofstream f(tmp);
      f << r.to_json() << "\n";
      if (!f) throw Error("eval recognition-2d: cannot write " + tmp);
    }
    std::filesystem::rename(tmp, path);
    std::ofstream t(std::filesystem::path(a.out) / "recognition2d.txt");
    for (const auto& table : r.tables()) t << table.to_text() << "\n";
  }
  if (a.json) {
    fmt::print("{}\n", r.to_json());
    return;
  }
  for (const auto& table : r.tables()) fmt::print("{}\n", table.to_text());
  fmt::print(
      "{} query trials x {} views, {} frames ({} without 2D features); index {} entries in {:.2f} s; {:.1f} "
      "s "
      "in all",
      r.query_trials, r.views.size(), r.query_frames, r.invalid_frames, r.entries, r.index_seconds,
      r.seconds);
  if (r.tracks > 0) fmt::print("; {} tracks ({} refused: no usable frame)", r.tracks, r.refused_tracks);
  if (!a.out.empty()) fmt::print("; wrote {}/recognition2d.json", a.out);
  fmt::print("\n");
}

}  // namespace

void add_eval_recognition2d_command(CLI::App& eval) {
  auto args = std::make_shared<EvalRecognition2DArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "recognition-2d", "Recognition from synthetic 2D views over the multi-view index (paper 7.2)");
  cmd->add_option("db", args->db, "labelled database (the prior and the classes)")->required();
  cmd->add_option("--test", args->test, "separate database of query trials (default: the database's own)");
  cmd->add_option("--split", args->split, "what a query must not find: trial, session or subject")
      ->capture_default_str();
  cmd->add_option("--views-az", args->views_az, "input view azimuths (first:step:last or a list), degrees")
      ->capture_default_str();
  cmd->add_option("--views-el", args->views_el, "input view elevations, degrees")->capture_default_str();
  cmd->add_option("--index-az", args->index_az, "azimuths of the index's views")->capture_default_str();
  cmd->add_option("--index-el", args->index_el, "elevations of the index's views")->capture_default_str();
  cmd->add_option("--method", args->method, "comma-separated methods: knn, lng")->capture_default_str();
  recognition::RecognizerOptions& r = args->o.recognition.recognizer;
  cmd->add_option("--k", r.k, "neighbours per frame")->capture_default_str();
  cmd->add_option("--window", r.graph.window, "LNG window w in frames")->capture_default_str();
  cmd->add_option("--s-max", r.graph.s_max, "LNG: largest database step per query frame")
      ->capture_default_str();
  cmd->add_option("--min-votes", r.min_votes, "fewer votes than this: unknown")->capture_default_str();
  cmd->add_option("--zero-step", r.graph.allow_zero_step,
                  "LNG: a path may stay on a database frame (2D default: false)")
      ->capture_default_str();
  cmd->add_option("--margin", r.margin, "unknown when the lead is below this fraction of the votes")
      ->capture_default_str();
  cmd->add_option("--noise", args->noise, "Gaussian noise per image coordinate, mm")->capture_default_str();
  cmd->add_option(
         "--noise-model", args->noise_model,
         "none (--noise) or dlc: the DeepLabCut stand-in (15 fps tracks of median 56 frames, pixels of "
         "unknown scale, jitter, dropouts, leg swaps; docs/recognition2d.md)")
      ->capture_default_str();
  cmd->add_option(
         "--pipeline", args->pipeline,
         "robust (likelihoods, missing points, swaps, smoothing; as recognize --input2d), plain (every "
         "point as given, per-frame votes) or auto (robust with --noise-model dlc, else plain)")
      ->capture_default_str();
  cmd->add_option("--likelihood", args->likelihood,
                  "robust pipeline: points below this likelihood are missing")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "random seed of the noise")->capture_default_str();
  add_robust2d_options(cmd, args->robust2d);
  cmd->add_option("--frames", args->frames, "at most this many frames per query and view (0 = all)")
      ->capture_default_str();
  cmd->add_option("--fps", args->fps, "index and query rate, Hz")->capture_default_str();
  cmd->add_option("--markerset", args->markerset, "marker set for all trials (default: each trial's)");
  cmd->add_option("--threads", args->threads, "(query, view) jobs in parallel (0 = all cores)")
      ->capture_default_str();
  cmd->add_option("--out", args->out, "folder for recognition2d.json and recognition2d.txt");
  cmd->add_flag("--json", args->json, "print recognition2d.json instead of tables");
  cmd->callback([args] { run(*args); });
}

}  // namespace quadmotion::cli
