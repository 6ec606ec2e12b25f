// The paper's figure 6: reconstruction error per view. Every labelled query trial is projected
// orthographically at every view of a grid, reconstructed with the full method
// (reconstruction::Reconstructor) and both baselines (the nearest neighbour's pose, the plain
// mean of the k neighbours) on the same input, and the errors are tabulated per gait and view
// (docs/reconstruction.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "quadmotion/lng.hpp"
#include "quadmotion/reconstruction/multiview_index.hpp"
#include "quadmotion/reconstruction/reconstructor.hpp"
#include "quadmotion/reconstruction/views.hpp"

namespace quadmotion {
class Database;
class Progress;
namespace report {
struct Table;
}  // namespace report
}  // namespace quadmotion

namespace quadmotion::eval {

// How a reconstructed (or baseline) pose is compared with the truth. Both are normalised
// (root at the origin, facing +X, mm); the error is the mean Euclidean distance (cm) over the
// head markers and the four hooves (plus the root marker with include_root).
struct ErrorMetric {
  enum class Align {
    kRoot,      // as they are: root-relative (a rigid offset of the markers against the root counts)
    kCentroid,  // the pose translated so that the centroid of the compared markers matches the truth's
                // (centred 2D input carries no translation, so this offset is unobservable)
  };
  Align align = Align::kRoot;
  bool include_root = false;  // count the root marker (Withers) too: 0 under kRoot
};
std::string align_name(ErrorMetric::Align align);         // "root", "centroid"
ErrorMetric::Align parse_align(const std::string& name);  // throws InvalidArgument

struct ReconstructionEvalOptions {
  // The input views: paper grid azimuth 0-180 step 5 x elevation 0-60 step 10.
  reconstruction::ViewGrid views = reconstruction::ViewGrid::parse("0:5:180", "0:10:60");
  reconstruction::MultiViewOptions index;  // the index's own grid (360 views by default)
  reconstruction::ReconstructionOptions reconstruction;
  retrieval::Exclude exclude = retrieval::Exclude::kSameTrial;
  double noise_mm = 0;
  // Per query trial and view, at most this many consecutive frames from the trial's middle
  // (0 = all); keeps a full grid affordable.
  int frames_per_query = 0;
  int max_queries_per_class = 0;  // 0 = every labelled trial
  int threads = 0;                // 0 = hardware concurrency; results do not depend on it
  ErrorMetric metric;
  // Diagnostics (oracles, not methods): oracle_view gives the reconstructor each input's true
  // view (ReconstructionOptions::known_view); oracle adds the method "oracle", the database
  // frame nearest to the truth under the metric (among the frames the query may use): the
  // lower bound of any method that returns a database pose.
  bool oracle_view = false;
  bool oracle = false;
  bool IsValid(std::string* error) const;
};

struct ReconstructionEvalResult {
  std::string split;  // "trial", "session", "subject" or "test"
  reconstruction::ViewGrid views;
  std::vector<std::string> classes;  // query gaits
  reconstruction::ReconstructionOptions reconstruction;
  ErrorMetric metric;
  bool oracle_view = false;
  std::vector<std::string> methods;  // "full", "nn", "mean" (and "oracle")
  // error_cm[method][class][view index]: mean error over head+hooves (cm, options.metric);
  // methods as listed; class "all" included. error_all_cm the same over all markers.
  std::map<std::string, std::map<std::string, std::vector<double>>> error_cm, error_all_cm;
  // view_error_deg[class][view index]: mean angle (degrees) between the estimated and the true view.
  std::map<std::string, std::vector<double>> view_error_deg;
  int64_t query_trials = 0, frames = 0;
  std::vector<std::string> figures;
  double seconds = 0;
  std::string to_json() const;  // reconstruction.json, keys in docs/reconstruction.md
  std::vector<report::Table> tables() const;
  // Mean over the cells with azimuth in [az0, az1] and elevation in [el0, el1].
  double mean_error(const std::string& method, const std::string& cls, double az0, double az1, double el0,
                    double el1) const;
  double mean_view_error(const std::string& cls, double az0, double az1, double el0, double el1) const;
};

// Reconstructs every labelled query trial (of `test`, else of `db` with options.exclude) at
// every view of options.views from its synthetic 2D projection, with the full method and both
// baselines on the same input. Throws InvalidArgument when !options.IsValid().
ReconstructionEvalResult evaluate_reconstruction(const Database& db, const Database* test,
                                                 const ReconstructionEvalOptions& options,
                                                 Progress* progress = nullptr);
// Heat maps (azimuth x elevation, blue low to red high), one per gait and method, SVG + PNG;
// result.figures lists their file names.
void write_reconstruction_figures(ReconstructionEvalResult& result, const std::filesystem::path& dir);

}  // namespace quadmotion::eval
