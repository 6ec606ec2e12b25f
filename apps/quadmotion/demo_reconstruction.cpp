// The demo's reconstruction step: a coarse figure-6 grid leave-one-horse-out on the default
// synthetic database, heat maps, headline rows (side views: full method versus both baselines).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "demo.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/reconstruction.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::cli {
namespace {

// A coarse grid on the synthetic default (leave-one-horse-out), the JSON, the figures and a
// table in `report`.
eval::ReconstructionEvalResult run_demo_evaluation(const Database& db, const std::filesystem::path& dir,
                                                   const std::string& figure_prefix,
                                                   report::HtmlReport& report) {
  eval::ReconstructionEvalOptions o;
  // A coarse grid and a short stretch of every trial keep the step within seconds.
  o.views = reconstruction::ViewGrid::parse("0:30:180", "0:30:60");
  o.index.grid = reconstruction::ViewGrid::parse("0:20:340", "0:20:80");
  o.exclude = retrieval::Exclude::kSameSubject;
  o.frames_per_query = 30;
  o.max_queries_per_class = 5;
  eval::ReconstructionEvalResult result = eval::evaluate_reconstruction(db, nullptr, o);
  std::filesystem::create_directories(dir);
  eval::write_reconstruction_figures(result, dir);
  {
    std::ofstream json(dir / "reconstruction.json");
    json << result.to_json() << "\n";
    if (!json) throw Error("quadmotion: cannot write " + (dir / "reconstruction.json").string());
  }
  report.add_heading("Reconstruction from 2D");
  report.add_paragraph(
      "3D poses reconstructed from 2D projections of every trial (the paper's section 6 and figure 6): the k "
      "nearest (frame, view) entries of the multi-view 2D index give a local PCA prior; the pose minimises "
      "prior, 2D control and smoothness energies, the view is taken from the neighbours and refined. Errors "
      "are mean distances (cm) of head and hooves; the baselines are the nearest neighbour's pose and the "
      "plain mean of the k neighbours. Queries never see their own horse.");
  for (const auto& t : result.tables()) report.add_table(t);
  for (const std::string& f : result.figures)
    if (f.find("_full") != std::string::npos)
      report.add_figure(figure_prefix + f,
                        "Reconstruction error per view (blue low, red high), like the paper's figure 6");
  return result;
}

}  // namespace

void demo_step_reconstruction(DemoContext& ctx) {
  const Database db = Database::open(ctx.database, /*read_only=*/true);
  const eval::ReconstructionEvalResult r =
      run_demo_evaluation(db, ctx.figures / "reconstruction", "figures/reconstruction/", *ctx.html);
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
