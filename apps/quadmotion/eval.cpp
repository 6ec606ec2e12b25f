// `quadmotion eval`: the evaluations of the paper's section 7 as subcommands. This file
// owns the parent command and `eval retrieval` (numerical precision-recall, Fig. 2, and the
// logical search, Fig. 3); other subcommands register themselves through
// add_eval_<name>_command (commands.hpp). Keys of the JSON files: docs/evaluation.md.
#include <fmt/format.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "commands.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/retrieval.hpp"
#include "quadmotion/progress.hpp"

namespace quadmotion::cli {
namespace {

namespace er = eval::retrieval;

// The command line binds straight to the library's options (their defaults are the CLI's);
// the rest are strings parsed in run_eval_retrieval.
struct EvalRetrievalArgs {
  er::EvalOptions o;
  std::string db, test, features = features::join_feature_sets(er::EvalOptions{}.feature_sets), exclude, out;
  std::string logical_zero_step = er::EvalOptions{}.logical_zero_step ? "on" : "off";
  bool json = false, no_numerical = false, no_logical = false, no_figures = false;
};

void run_eval_retrieval(const EvalRetrievalArgs& a) {
  er::EvalOptions o = a.o;
  o.feature_sets = features::parse_feature_sets(a.features);
  if (a.logical_zero_step != "on" && a.logical_zero_step != "off")
    throw InvalidArgument("eval retrieval: --logical-zero-step: expected on or off, found '" +
                          a.logical_zero_step + "'");
  o.logical_zero_step = a.logical_zero_step == "on";
  o.numerical = !a.no_numerical;
  o.logical = !a.no_logical;
  // Default: a query must not find its own trial; with a separate test database nothing
  // needs excluding.
  o.exclude = !a.exclude.empty()
                  ? retrieval::parse_exclude(a.exclude)
                  : (a.test.empty() ? retrieval::Exclude::kSameTrial : retrieval::Exclude::kNone);
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("eval retrieval: " + error);

  const Database db = Database::open(a.db, /*read_only=*/true);
  std::optional<Database> test;
  if (!a.test.empty()) test.emplace(Database::open(a.test, /*read_only=*/true));
  Progress progress("evaluation", 1000);  // evaluate_retrieval reports per mille of its queries
  const auto ev = er::evaluate_retrieval(db, test ? &*test : nullptr, o, &progress);
  std::string wrote;
  if (!a.out.empty()) {
    er::write_evaluation(ev, a.out, /*figures=*/!a.no_figures);
    wrote = a.out;
  }
  if (a.json) {
    nlohmann::json j;
    if (!ev.numerical.empty()) j["retrieval"] = nlohmann::json::parse(ev.retrieval_json());
    if (!ev.logical.empty()) j["logical"] = nlohmann::json::parse(ev.logical_json());
    fmt::print("{}\n", j.dump(1));
    return;
  }
  fmt::print("{}", ev.headline().to_text());
  fmt::print("{} database cycles, {} query cycles ({} skipped: frames without features)", ev.database_cycles,
             ev.query_cycles, ev.skipped_queries);
  if (!wrote.empty())
    fmt::print("; wrote {}/retrieval.json, logical.json{}", wrote,
               a.no_figures ? "" : ", precision_recall.svg/png, logical.svg/png");
  fmt::print("\n");
}

void add_eval_retrieval_command(CLI::App& eval) {
  auto args = std::make_shared<EvalRetrievalArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "retrieval", "Precision-recall of stride-cycle queries (paper Fig. 2) and the logical search (Fig. 3)");
  cmd->add_option("db", args->db,
                  "database with stride cycles (stored by `quadmotion cycles`, else detected)")
      ->required();
  cmd->add_option("--test", args->test,
                  "separate database of query cycles (default: the database's own cycles)");
  cmd->add_option("--features", args->features, "comma-separated feature sets: pos, vel, acc")
      ->capture_default_str();
  cmd->add_option(
      "--exclude", args->exclude,
      "what a query must not find: none, same-trial, same-session, same-subject (default: same-trial, "
      "or none with --test)");
  cmd->add_option("--fps", args->o.fps, "feature rate in Hz (0 = each trial's own)")->capture_default_str();
  cmd->add_option("--hoof", args->o.hoof, "reference hoof of the cycles: lf, rf, lh, rh")
      ->capture_default_str();
  cmd->add_option("--markerset", args->o.markerset, "marker set for all trials (default: each trial's)");
  cmd->add_option("--k-cap", args->o.k_cap, "largest k of the growing search")->capture_default_str();
  cmd->add_option("--logical-k", args->o.logical_k,
                  "fixed k of the logical search (with --logical-k-per-cycle 0)")
      ->capture_default_str();
  cmd->add_option("--logical-k-per-cycle", args->o.logical_k_per_cycle,
                  "logical search: k = this x the database's stride cycles (0 = the fixed --logical-k)")
      ->capture_default_str();
  cmd->add_option("--logical-cost-ratio", args->o.logical_cost_ratio,
                  "logical search: accept a full path only when its cost is at most this multiple of the "
                  "query's cheapest (0 = every full path)")
      ->capture_default_str();
  cmd->add_option("--logical-zero-step", args->logical_zero_step,
                  "logical search: on = the database may stay on a frame (time-warp tolerance), off")
      ->capture_default_str();
  cmd->add_option("--queries", args->o.max_queries_per_class,
                  "at most this many query cycles per class (0 = all)")
      ->capture_default_str();
  cmd->add_option("--s-max", args->o.graph.s_max, "LNG: largest database step per query frame")
      ->capture_default_str();
  cmd->add_option("--out", args->out, "folder for retrieval.json, logical.json and the figures");
  cmd->add_flag("--no-numerical", args->no_numerical, "skip the precision-recall search");
  cmd->add_flag("--no-logical", args->no_logical, "skip the logical search");
  cmd->add_flag("--no-figures", args->no_figures, "write the JSON files only");
  cmd->add_flag("--json", args->json, "print {\"retrieval\": ..., \"logical\": ...} instead of the table");
  cmd->callback([args] { run_eval_retrieval(*args); });
}

}  // namespace

void add_eval_command(CLI::App& app) {
  CLI::App* eval =
      app.add_subcommand("eval", "Evaluations of the paper's section 7 (retrieval, recognition, ...)");
  eval->require_subcommand(1);
  add_eval_retrieval_command(*eval);
  add_eval_recognition_command(*eval);
  add_eval_recognition2d_command(*eval);
  add_eval_reconstruction_command(*eval);
}

}  // namespace quadmotion::cli
