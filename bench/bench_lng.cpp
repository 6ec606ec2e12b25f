// LNG motion search: a 30-frame query (1 s at 30 Hz) with k = 256 against synthetic pos
// features of 9,000, 36,000 and 144,000 frames at 30 Hz (5 horses x walk, trot, 3 trials
// of 10, 40 or 160 s). Reported: the whole search (30 kNN searches plus the graph), the
// graph alone over precomputed kNN sets, and one push of the windowed graph (w = 10) that
// online recognition does per frame. Single-threaded.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/synth.hpp"

namespace qf = quadmotion::features;
namespace qi = quadmotion::index;
namespace qr = quadmotion::retrieval;
namespace qs = quadmotion::synth;

namespace {

struct Fixture {
  qf::FeatureDatabase db;
  std::unique_ptr<qi::KnnIndex> index;
  qf::FeatureMatrix query;  // 30 frames of a walk by a horse that is not in the database
  std::vector<std::vector<qi::Neighbour>> sets;
};

const Fixture& fixture(double seconds) {
  static std::map<double, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[seconds];
  if (slot) return *slot;
  slot = std::make_unique<Fixture>();
  qs::SynthOptions so;
  so.fps = 30;
  so.seconds = seconds;
  const auto& set = quadmotion::builtin_markerset(so.markerset);
  std::vector<quadmotion::Motion> motions;
  for (int h = 0; h < so.horses; ++h)
    for (qs::Gait g : so.gaits)
      for (int t = 1; t <= so.trials; ++t) motions.push_back(qs::generate_trial(so, h, g, t).motion);
  qf::FeatureOptions fo;
  slot->db = qf::build_feature_database(motions, set, fo);
  slot->index = std::make_unique<qi::KnnIndex>(slot->db.values().data(), slot->db.rows(), slot->db.dim());
  qs::SynthOptions other = so;
  other.seed = 99;
  other.seconds = 10;
  const auto q = qf::compute_features(qs::generate_trial(other, 0, qs::Gait::kWalk, 1).motion, set, fo.set);
  slot->query = q;
  slot->query.frames = 30;
  slot->query.values.assign(q.row(60), q.row(90));
  slot->query.valid.assign(30, 1);
  for (int64_t i = 0; i < 30; ++i) slot->sets.push_back(slot->index->knn(slot->query.row(i), 256));
  return *slot;
}

void BM_MotionSearch(benchmark::State& state) {
  const Fixture& f = fixture(static_cast<double>(state.range(0)));
  qr::LngOptions o;
  o.k = 256;
  size_t matches = 0;
  for (auto _ : state) {
    auto r = qr::search_motion(f.db, *f.index, f.query, o);
    matches = r.matches.size();
    benchmark::DoNotOptimize(r);
  }
  state.counters["rows"] = static_cast<double>(f.db.rows());
  state.counters["matches"] = static_cast<double>(matches);
}

void BM_GraphOnly(benchmark::State& state) {
  const Fixture& f = fixture(static_cast<double>(state.range(0)));
  qr::LngOptions o;
  o.k = 256;
  for (auto _ : state) benchmark::DoNotOptimize(qr::search_motion(f.db, f.sets, o));
  state.counters["rows"] = static_cast<double>(f.db.rows());
}

void BM_WindowedPush(benchmark::State& state) {
  const Fixture& f = fixture(static_cast<double>(state.range(0)));
  qr::LngGraph g(f.db, {3, false, 10});
  for (int i = 0; i < 10; ++i) g.push(f.sets[static_cast<size_t>(i)]);  // a full window
  size_t i = 10;
  for (auto _ : state) {
    g.push(f.sets[i % f.sets.size()]);
    benchmark::DoNotOptimize(g.paths().data());
    ++i;
  }
  state.counters["paths_w10"] = static_cast<double>(g.count_paths(10));
}

}  // namespace

BENCHMARK(BM_MotionSearch)
    ->Arg(10)
    ->Arg(40)
    ->Arg(160)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_GraphOnly)
    ->Arg(10)
    ->Arg(40)
    ->Arg(160)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_WindowedPush)
    ->Arg(40)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK_MAIN();
