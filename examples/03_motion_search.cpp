// Example 3: LNG motion search (the paper's section 4.2; Krueger et al. 2010).
//
//   ./build/examples/03_motion_search
//
// A query of M frames becomes a path search in the lazy neighbourhood graph: the k nearest
// database frames of every query frame are the nodes, and a node continues a path when it
// lies 1..s_max frames after the previous node in the same trial. A match is a database
// segment that follows the whole query; the best matches come back by mean distance.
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
  fo.fps = 30.0;  // F_M15 at 30 Hz
  const qm::features::FeatureDatabase db = qm::features::build_feature_database(data.database, markerset, fo);
  const qm::index::KnnIndex index(db.values().data(), db.rows(), db.dim());

  // The query: one second (30 frames) of the last query trial, from 2 s in.
  const qm::Motion& query = data.queries.back();
  const qm::features::FeatureMatrix all = qm::features::query_features(query, markerset, fo);
  qm::features::FeatureMatrix q = all;
  q.frames = 30;
  q.values.assign(all.row(60), all.row(60) + 30 * all.dim());
  q.valid.assign(30, 1);

  qm::retrieval::LngOptions lo;  // k = 256 neighbours per frame, s_max = 3 (the paper's)
  lo.top = 5;
  const qm::retrieval::MotionSearchResult r = qm::retrieval::search_motion(db, index, q, lo);
  std::printf("query: %s (%s), frames 60-89 at 30 Hz; %lld full-length paths, kNN %.2f ms, graph %.2f ms\n",
              query.meta.name.c_str(), query.meta.label.c_str(), static_cast<long long>(r.full_paths),
              1e3 * r.knn_seconds, 1e3 * r.graph_seconds);
  for (const auto& m : r.matches) {
    const auto& t = db.trials[m.trial_index];
    std::printf("  %-34s %-6s frames %5lld-%-5lld (own rate)  cost %6.1f mm\n", t.name.c_str(),
                t.label.c_str(), static_cast<long long>(m.start), static_cast<long long>(m.end), m.cost);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "%s\n", e.what());
  return 1;
}
