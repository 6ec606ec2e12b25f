// `quadmotion eval reconstruction DB [--test DB2 | --split trial|session|subject] [--az A]
// [--el E] [--k K] [--alpha --beta --gamma] [--frames N] [--out DIR] [--json]`: the paper's
// figure 6. Every labelled query trial is projected at every view of the grid and
// reconstructed with the full method and both baselines; mean errors (cm, head and hooves)
// per (azimuth, elevation) and gait, heat maps and reconstruction.json in --out. Keys:
// docs/reconstruction.md.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/reconstruction.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::cli {
namespace {

struct EvalReconstructionArgs {
  std::string db, test, split = "trial", az = "0:5:180", el = "0:10:60", index_az = "0:10:350",
                        index_el = "0:10:90", out, align = "root";
  reconstruction::ReconstructionOptions r;
  int frames = 0, max_queries = 0, threads = 0;
  double noise = 0, fps = 30.0;
  bool json = false, no_figures = false, no_refine = false, include_root = false, oracle_view = false,
       oracle = false;
};

void run(const EvalReconstructionArgs& a) {
  using reconstruction::ViewGrid;
  eval::ReconstructionEvalOptions eo;
  eo.views = ViewGrid::parse(a.az, a.el);
  eo.index.grid = ViewGrid::parse(a.index_az, a.index_el);
  eo.index.fps = a.fps;
  eo.reconstruction = a.r;
  eo.reconstruction.refine_view = !a.no_refine;
  eo.frames_per_query = a.frames;
  eo.max_queries_per_class = a.max_queries;
  eo.threads = a.threads;
  eo.noise_mm = a.noise;
  eo.metric.align = eval::parse_align(a.align);
  eo.metric.include_root = a.include_root;
  eo.oracle_view = a.oracle_view;
  eo.oracle = a.oracle;
  if (a.split == "trial")
    eo.exclude = a.test.empty() ? retrieval::Exclude::kSameTrial : retrieval::Exclude::kNone;
  else if (a.split == "session")
    eo.exclude = retrieval::Exclude::kSameSession;
  else if (a.split == "subject")
    eo.exclude = retrieval::Exclude::kSameSubject;
  else
    throw InvalidArgument("eval reconstruction: --split: expected trial, session or subject, found '" +
                          a.split + "'");
  std::string error;
  if (!eo.IsValid(&error)) throw InvalidArgument("eval reconstruction: " + error);
  const Database db = Database::open(a.db, /*read_only=*/true);
  std::unique_ptr<Database> test;
  if (!a.test.empty()) test = std::make_unique<Database>(Database::open(a.test, /*read_only=*/true));
  Progress progress("reconstruction", 1000);  // evaluate() reports per mille of its (trial, view) jobs
  eval::ReconstructionEvalResult result = eval::evaluate_reconstruction(db, test.get(), eo, &progress);
  progress.finish();
  if (!a.out.empty()) {
    std::filesystem::create_directories(a.out);
    if (!a.no_figures) eval::write_reconstruction_figures(result, a.out);
    const auto path = std::filesystem::path(a.out) / "reconstruction.json";
    const auto tmp = path.string() + ".tmp";
    {
      std::ofstream f(tmp);
      f << result.to_json() << "\n";
      if (!f) throw Error("eval reconstruction: cannot write " + tmp);
    }
    std::filesystem::rename(tmp, path);
  }
  if (a.json) {
    fmt::print("{}\n", result.to_json());
    return;
  }
  for (const auto& table : result.tables()) fmt::print("{}\n", table.to_text());
  fmt::print("{} query trials x {} views, {} frames in {:.1f} s", result.query_trials, result.views.size(),
             result.frames, result.seconds);
  if (!a.out.empty())
    fmt::print("; wrote {}/reconstruction.json and {} figures", a.out, result.figures.size());
  fmt::print("\n");
}

}  // namespace

void add_eval_reconstruction_command(CLI::App& eval) {
  auto a = std::make_shared<EvalReconstructionArgs>();
  CLI::App* cmd = eval.add_subcommand("reconstruction", "Reconstruction error per view (paper Fig. 6)");
  cmd->add_option("db", a->db, "database (the multi-view index and the 3D prior)")->required();
  cmd->add_option("--test", a->test,
                  "separate database of query trials (default: the database's own trials)");
  cmd->add_option("--split", a->split,
                  "what a query must not find: trial, session or subject (ignored with --test)")
      ->capture_default_str();
  cmd->add_option("--az", a->az, "input azimuths first:step:last or a list, degrees")->capture_default_str();
  cmd->add_option("--el", a->el, "input elevations, degrees")->capture_default_str();
  cmd->add_option("--index-az", a->index_az, "azimuths of the multi-view index")->capture_default_str();
  cmd->add_option("--index-el", a->index_el, "elevations of the multi-view index")->capture_default_str();
  cmd->add_option("--fps", a->fps, "index and input rate in Hz")->capture_default_str();
  cmd->add_option("--k", a->r.k, "neighbours per frame")->capture_default_str();
  cmd->add_option("--alpha", a->r.alpha, "prior weight")->capture_default_str();
  cmd->add_option("--beta", a->r.beta, "2D control weight")->capture_default_str();
  cmd->add_option("--gamma", a->r.gamma, "smoothness weight")->capture_default_str();
  cmd->add_option("--components", a->r.components, "PCA components (0 = explain --variance)")
      ->capture_default_str();
  cmd->add_option("--variance", a->r.variance, "explained variance that picks the components")
      ->capture_default_str();
  cmd->add_flag("--no-refine", a->no_refine, "keep the view from the neighbours (no Ceres refinement)");
  cmd->add_flag("--distinct,!--no-distinct", a->r.distinct_frames,
                "neighbours are k distinct database frames (each at its nearest view)");
  cmd->add_flag("--trunk,!--no-trunk", a->r.trunk_points,
                "use the root and heading 2D points in the control energy (default) or only the five "
                "F_2D10 points (the paper)");
  cmd->add_option("--placement-sigma", a->r.placement_sigma,
                  "with trunk points: prior sigma (mm) of the marker placement offset (0 = off)")
      ->capture_default_str();
  cmd->add_flag("--static-camera,!--moving-camera", a->r.static_camera,
                "the view is pooled over the frames so far (a static camera; default) or per frame");
  cmd->add_option("--view-gate", a->r.view_gate,
                  "static camera: neighbours only from index views within this many degrees of the pooled "
                  "view (0 = off)")
      ->capture_default_str();
  cmd->add_option("--refine-range", a->r.refine_range, "degrees the view refinement may move")
      ->capture_default_str();
  cmd->add_option("--candidates", a->r.candidates, "with --distinct: search up to N x k entries")
      ->capture_default_str();
  cmd->add_option("--align", a->align,
                  "error alignment: root (root-relative poses) or centroid (translated onto the truth's "
                  "head+hooves centroid)")
      ->capture_default_str();
  cmd->add_flag("--include-root", a->include_root, "count the root marker in the error too");
  cmd->add_flag("--oracle-view", a->oracle_view, "diagnostic: give the reconstructor the true view");
  cmd->add_flag("--oracle", a->oracle,
                "diagnostic: add the method 'oracle' (the database frame nearest to the truth)");
  cmd->add_option("--frames", a->frames,
                  "at most N frames from the middle of each query trial per view (0 = all)")
      ->capture_default_str();
  cmd->add_option("--max-queries", a->max_queries, "at most N query trials per gait (0 = all)")
      ->capture_default_str();
  cmd->add_option("--noise", a->noise, "Gaussian 2D noise, mm per coordinate")->capture_default_str();
  cmd->add_option("--threads", a->threads, "jobs in parallel (0 = all cores)")->capture_default_str();
  cmd->add_option("--out", a->out, "folder for reconstruction.json and the heat maps");
  cmd->add_flag("--no-figures", a->no_figures, "write reconstruction.json only");
  cmd->add_flag("--json", a->json, "print reconstruction.json instead of tables");
  cmd->callback([a] { run(*a); });
}

}  // namespace quadmotion::cli
