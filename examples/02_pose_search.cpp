// Example 2: kNN pose search (the paper's section 4.2, first step).
//
//   ./build/examples/02_pose_search
//
// Builds the F_M15 pose features (head and four hooves after normalising each frame: root at
// the origin, facing +X) of the database trials at 30 Hz, indexes them in a kd-tree, and asks
// for the 5 database frames nearest to one frame of a query trial the database does not hold.
#include <cstdio>
#include <exception>

#include "example_data.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"

namespace qm = quadmotion;

int main() try {
  const example::ExampleData data = example::load_example_data();
  example::print_source(data);
  const qm::MarkerSet& markerset = qm::builtin_markerset(data.markerset);

  qm::features::FeatureOptions fo;
  fo.set = qm::features::FeatureSet::kPos;  // F_M15: 5 points x 3, mm
  fo.fps = 30.0;                            // every trial resampled to 30 Hz, as the paper searches
  const qm::features::FeatureDatabase db = qm::features::build_feature_database(data.database, markerset, fo);
  const qm::index::KnnIndex index(db.values().data(), db.rows(), db.dim());
  std::printf("database: %zu trials, %lld frames at 30 Hz, dim %d\n", db.trials.size(),
              static_cast<long long>(db.rows()), db.dim());

  // The query: frame 45 (1.5 s in) of the first query trial, with the same feature options.
  const qm::Motion& query = data.queries.front();
  const qm::features::FeatureMatrix q = qm::features::query_features(query, markerset, fo);
  const int64_t f = 45;
  std::printf("query: %s (%s), frame %lld at 30 Hz\n", query.meta.name.c_str(), query.meta.label.c_str(),
              static_cast<long long>(f));
  for (const auto& m : qm::retrieval::search_pose(db, index, q.row(f), 5)) {
    const auto& t = db.trials[m.trial_index];
    std::printf("  %-34s %-6s frame %5lld (own rate)  distance %6.1f mm\n", t.name.c_str(), t.label.c_str(),
                static_cast<long long>(m.frame), m.distance);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "%s\n", e.what());
  return 1;
}
