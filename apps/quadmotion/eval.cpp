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
#include "quadmotion/evaluation.hpp"

namespace quadmotion::cli {
namespace {

struct EvalRetrievalArgs {
  std::string db, test, features = "pos,vel,acc", exclude, out, hoof = "lf", markerset;
  double fps = 30.0;
  int k_cap = 4096, logical_k = 256, queries = 0, s_max = 3;
  double logical_cost_ratio = retrieval::EvalOptions{}.logical_cost_ratio,
         logical_k_per_cycle = retrieval::EvalOptions{}.logical_k_per_cycle;
  std::string logical_zero_step = retrieval::EvalOptions{}.logical_zero_step ? "on" : "off";
  bool json = false, no_numerical = false, no_logical = false, no_figures = false;
};

void run_eval_retrieval(const EvalRetrievalArgs& a) {
  retrieval::EvalOptions o;
  o.feature_sets = features::parse_feature_sets(a.features);
  o.fps = a.fps;
  o.markerset = a.markerset;
  o.hoof = a.hoof;
  o.k_cap = a.k_cap;
  o.logical_k = a.logical_k;
  o.logical_cost_ratio = a.logical_cost_ratio;
  o.logical_k_per_cycle = a.logical_k_per_cycle;
  if (a.logical_zero_step != "on" && a.logical_zero_step != "off")
    throw InvalidArgument("eval retrieval: --logical-zero-step: expected on or off, found '" +
                          a.logical_zero_step + "'");
  o.logical_zero_step = a.logical_zero_step == "on";
  o.max_queries_per_class = a.queries;
  o.s_max = a.s_max;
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
  const auto ev = retrieval::evaluate_retrieval(db, test ? &*test : nullptr, o, /*show_progress=*/true);
  std::string wrote;
  if (!a.out.empty()) {
    retrieval::write_evaluation(ev, a.out, /*figures=*/!a.no_figures);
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
  cmd->add_option("--fps", args->fps, "feature rate in Hz (0 = each trial's own)")->capture_default_str();
  cmd->add_option("--hoof", args->hoof, "reference hoof of the cycles: lf, rf, lh, rh")
      ->capture_default_str();
  cmd->add_option("--markerset", args->markerset, "marker set for all trials (default: each trial's)");
  cmd->add_option("--k-cap", args->k_cap, "largest k of the growing search")->capture_default_str();
  cmd->add_option("--logical-k", args->logical_k,
                  "fixed k of the logical search (with --logical-k-per-cycle 0)")
      ->capture_default_str();
  cmd->add_option("--logical-k-per-cycle", args->logical_k_per_cycle,
                  "logical search: k = this x the database's stride cycles (0 = the fixed --logical-k)")
      ->capture_default_str();
  cmd->add_option("--logical-cost-ratio", args->logical_cost_ratio,
                  "logical search: accept a full path only when its cost is at most this multiple of the "
                  "query's cheapest (0 = every full path)")
      ->capture_default_str();
  cmd->add_option("--logical-zero-step", args->logical_zero_step,
                  "logical search: on = the database may stay on a frame (time-warp tolerance), off")
      ->capture_default_str();
  cmd->add_option("--queries", args->queries, "at most this many query cycles per class (0 = all)")
      ->capture_default_str();
  cmd->add_option("--s-max", args->s_max, "LNG: largest database step per query frame")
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
