// The demo's reconstruction step: a coarse figure-6 grid leave-one-horse-out on the default
// synthetic database, heat maps, headline rows (side views: full method versus both baselines).
#include <cstdio>

#include "demo.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/reconstruction.hpp"

namespace quadmotion::cli {

void demo_step_reconstruction(DemoContext& ctx) {
  const Database db = Database::open(ctx.database, /*read_only=*/true);
  const reconstruction::EvalResult r = reconstruction::run_demo_evaluation(
      db, ctx.figures / "reconstruction", "figures/reconstruction/", *ctx.html);
  const double full = r.mean_error("full", "all", 60, 120, 0, 20);
  const double mean = r.mean_error("mean", "all", 60, 120, 0, 20);
  const double nn = r.mean_error("nn", "all", 60, 120, 0, 20);
  char value[128];
  std::snprintf(value, sizeof value, "full %.2f cm, k-mean %.2f cm, nn %.2f cm", full, mean, nn);
  ctx.add_headline("reconstruction from 2D, leave-one-horse-out", "side-view error (head+hooves)", value);
  std::snprintf(value, sizeof value, "full %.2f cm, k-mean %.2f cm",
                r.mean_error("full", "all", -1e9, 1e9, -90, 90),
                r.mean_error("mean", "all", -1e9, 1e9, -90, 90));
  ctx.add_headline("reconstruction from 2D, leave-one-horse-out", "grid-mean error (head+hooves)", value);
}

}  // namespace quadmotion::cli
