// The demo's retrieval step: stride cycles as queries, leave-one-horse-out on the default
// synthetic database; precision-recall (the paper's Fig. 2) and the logical search (Fig. 3).
#include <fmt/format.h>

#include <cmath>
#include <set>

#include "demo.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/eval/retrieval.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::cli {
namespace {

namespace er = eval::retrieval;

// Evaluates `db` (exclude same-subject when it has several subjects, else same-trial),
// writes everything into `dir` and adds a heading, the headline table and both figures
// (paths relative to `report_dir`) to `report`.
er::RetrievalEvaluation add_retrieval_evaluation(const Database& db, const std::filesystem::path& dir,
                                                 const std::filesystem::path& report_dir,
                                                 report::HtmlReport& report, const er::EvalOptions& options) {
  er::EvalOptions o = options;
  std::set<std::string> subjects;
  for (const auto& t : db.trials()) subjects.insert(t.subject);
  o.exclude = subjects.size() > 1 ? retrieval::Exclude::kSameSubject : retrieval::Exclude::kSameTrial;
  er::RetrievalEvaluation ev = er::evaluate_retrieval(db, nullptr, o);
  er::write_evaluation(ev, dir);
  report.add_heading("Retrieval: numerical and logical similarity (paper Fig. 2 and 3)");
  report.add_paragraph(fmt::format(
      "{} stride cycles ({} reference hoof) as queries against the same database, excluding {}; LNG motion "
      "search at "
      "{:g} Hz with growing k for precision-recall, k = {} for the iterative logical search. The paper "
      "reports 97% "
      "precision up to 97% recall for walk, better trot results with velocity and acceleration features than "
      "with "
      "positions, and convergence of the logical search after about four iterations without false positives.",
      ev.query_cycles, o.hoof, retrieval::exclude_name(o.exclude), o.fps,
      ev.logical.empty() ? 0 : ev.logical.front().k));
  report.add_table(ev.headline());
  const auto rel = std::filesystem::relative(dir, report_dir);
  if (!ev.numerical.empty())
    report.add_figure(
        (rel / "precision_recall.svg").string(),
        "Precision-recall of the median query of each class (solid) and the mean over all queries (dashed)");
  if (!ev.logical.empty())
    report.add_figure((rel / "logical.svg").string(),
                      "New cycles per iteration of the logical search (median seed)");
  return ev;
}

}  // namespace

void demo_step_retrieval(DemoContext& ctx) {
  const Database db = Database::open(ctx.database, /*read_only=*/true);
  er::EvalOptions options;
  // A sample of the queries keeps the demo quick; `quadmotion eval retrieval` runs them all.
  options.max_queries_per_class = 20;
  const auto ev = add_retrieval_evaluation(db, ctx.figures / "retrieval", ctx.out, *ctx.html, options);
  for (const auto& f : ev.numerical)
    for (const auto& c : f.classes) {
      const double p = c.mean_precision_at_recall;
      ctx.add_headline(
          "retrieval, leave-one-horse-out",
          fmt::format("{} {}: mean precision at recall 97%", features::feature_set_name(f.set), c.label),
          std::isnan(p) ? "not reached"
                        : fmt::format("{:.1f}% ({}/{} queries)", 100 * p, c.reached, c.queries.size()));
    }
  for (const auto& f : ev.logical)
    for (const auto& c : f.classes)
      ctx.add_headline(fmt::format("retrieval, logical search (k = {})", f.k),
                       fmt::format("{} {}: iterations / found / false positives",
                                   features::feature_set_name(f.set), c.label),
                       fmt::format("{:.1f} / {:.0f}% / {}", c.mean_iterations, 100 * c.mean_found_fraction,
                                   c.total_false_positives));
}

}  // namespace quadmotion::cli
