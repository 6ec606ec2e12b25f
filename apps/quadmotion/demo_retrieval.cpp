// The demo's retrieval step: stride cycles as queries, leave-one-horse-out on the default
// synthetic database; precision-recall (the paper's Fig. 2) and the logical search (Fig. 3).
#include <fmt/format.h>

#include <cmath>

#include "demo.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/evaluation.hpp"

namespace quadmotion::cli {

void demo_step_retrieval(DemoContext& ctx) {
  const Database db = Database::open(ctx.database, /*read_only=*/true);
  retrieval::EvalOptions options;
  // A sample of the queries keeps the demo quick; `quadmotion eval retrieval` runs them all.
  options.max_queries_per_class = 20;
  const auto ev =
      retrieval::add_retrieval_evaluation(db, ctx.figures / "retrieval", ctx.out, *ctx.html, options);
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
