// The demo's recognition step: kNN and LNG voting leave-one-horse-out on the default
// synthetic database, figures like the paper's 4 and 5, headline rows.
#include <cstdio>
#include <fstream>

#include "demo.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/recognition.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::cli {
namespace {

// Builds the feature database at 30 Hz (vel features, the recognition default), evaluates
// with options.exclude, writes recognition.json and the figures into `dir`, and adds a
// heading, the headline and per-group tables and the figures to `report` (figure
// references are `figure_prefix` + file name, e.g. "figures/recognition/").
eval::RecognitionEvaluation run_demo_evaluation(const Database& db, const std::filesystem::path& dir,
                                                const std::string& figure_prefix, report::HtmlReport& report,
                                                const eval::RecognitionOptions& options) {
  features::FeatureOptions fo;
  fo.set = features::FeatureSet::kVel;  // the recognition default (docs/recognition.md)
  fo.fps = 30.0;
  const features::FeatureDatabase fdb = features::build_feature_database(db, fo);
  const index::KnnIndex index(fdb.values().data(), fdb.rows(), fdb.dim());
  eval::RecognitionEvaluation result = eval::evaluate_recognition(fdb, index, nullptr, options, 0);
  eval::write_recognition_figures(result, dir);
  {
    std::ofstream json(dir / "recognition.json");
    json << result.to_json() << "\n";
    if (!json) throw Error("quadmotion: cannot write " + (dir / "recognition.json").string());
  }
  report.add_heading("Action recognition");
  report.add_paragraph(
      "Per-frame gait recognition (the paper's section 7.2): kNN voting lets the k nearest database frames "
      "vote for their trial's class; LNG voting counts only the end poses of lazy-neighbourhood-graph paths "
      "that reach back over the window. Queries never see their own " +
      std::string(result.split == "subject" ? "horse" : result.split) + ".");
  const auto tables = result.tables();
  if (!tables.empty()) report.add_table(tables.front());
  if (tables.size() > 1) report.add_table(tables[1]);
  for (const std::string& f : result.figures)
    for (const recognition::MethodInfo& m : recognition::kMethods)
      if (f.rfind(std::string(m.figure) + "_" + m.name + "_", 0) == 0)
        report.add_figure(figure_prefix + f, m.figure_caption);
  return result;
}

}  // namespace

void demo_step_recognition(DemoContext& ctx) {
  const Database db = Database::open(ctx.database, /*read_only=*/true);
  eval::RecognitionOptions options;
  options.exclude = retrieval::Exclude::kSameSubject;
  const eval::RecognitionEvaluation r =
      run_demo_evaluation(db, ctx.figures / "recognition", "figures/recognition/", *ctx.html, options);
  for (const auto& me : r.methods) {
    char value[64];
    std::snprintf(value, sizeof value, "%.2f%% (%lld frames)", 100 * me.known.accuracy(),
                  static_cast<long long>(me.known.frames));
    ctx.add_headline("recognition, leave-one-horse-out",
                     recognition::method_name(me.method) + " voting: frames correct", value);
  }
}

}  // namespace quadmotion::cli
