// Online recogniser throughput on the synthetic default database (5 horses x walk, trot x
// 3 trials x 10 s at 120 Hz, seed 1; features at 30 Hz): frames per second, one thread,
// k = 256, w = 10. kNN = one kNN search and the vote count; LNG adds the windowed graph.
// The query is horse H1's first walk trial against the other four horses. Two configurations:
// the paper's (pos features, no gate) and quadmotion's default (vel features, the distance
// gate calibrated with calibrate_gate on the four other horses, quantile 0.99).
#include <benchmark/benchmark.h>

#include <memory>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/synth.hpp"

namespace {

using namespace quadmotion;

struct Fixture {
  features::FeatureDatabase db;
  std::unique_ptr<index::KnnIndex> index;
  recognition::ClassMap classes;
  index::RowRanges excluded;
  int query = 0;                // trial index
  recognition::GateRadii gate;  // vel fixture only
};

Fixture make_fixture(features::FeatureSet set) {
  Fixture x;
  {
    synth::SynthOptions o;
    std::vector<Motion> motions;
    for (int h = 0; h < o.horses; ++h)
      for (synth::Gait g : o.gaits)
        for (int take = 1; take <= o.trials; ++take)
          motions.push_back(synth::generate_trial(o, h, g, take).motion);
    features::FeatureOptions fo;
    fo.fps = 30.0;
    fo.set = set;
    x.db = features::build_feature_database(motions, builtin_markerset(o.markerset), fo);
    x.index = std::make_unique<index::KnnIndex>(x.db.values().data(), x.db.rows(), x.db.dim());
    x.classes = recognition::class_map(x.db);
    x.excluded =
        retrieval::excluded_rows(x.db, retrieval::Exclude::kSameSubject, retrieval::identity_of(x.db, 0));
    if (set == features::FeatureSet::kVel)
      x.gate = recognition::calibrate_gate(x.db, *x.index, x.classes, {}, retrieval::Exclude::kSameSubject,
                                           0.99, x.excluded, 3, 0);
  }
  return x;
}

const Fixture& fixture(bool vel) {
  static const Fixture pos = make_fixture(features::FeatureSet::kPos);
  static const Fixture v = make_fixture(features::FeatureSet::kVel);
  return vel ? v : pos;
}

void run(benchmark::State& state, bool lng, bool vel = false) {
  const Fixture& f = fixture(vel);
  recognition::RecognizerOptions o;
  o.k = static_cast<int>(state.range(0));
  o.window = static_cast<int>(state.range(1));
  o.lng = lng;
  o.radius = f.gate.radius;
  o.path_radius = f.gate.path_radius;
  recognition::Recognizer rec(f.db, *f.index, f.classes, o, f.excluded);
  const auto& t = f.db.trials[static_cast<size_t>(f.query)];
  int64_t r = 0, frames = 0, voters = 0;
  for (auto _ : state) {
    const auto& res = rec.push(f.db.row(t.first_row + r));
    voters += lng ? res.lng.voters : res.knn.voters;
    benchmark::DoNotOptimize(res.knn.label);
    if (++r == t.num_rows) r = 0;  // wrap around: the window keeps sliding
    ++frames;
  }
  state.SetItemsProcessed(frames);
  state.counters["rows"] = static_cast<double>(f.db.rows());
  state.counters["voters"] = frames ? static_cast<double>(voters) / frames : 0.0;
}

void BM_RecognizerKnn(benchmark::State& state) { run(state, false); }
void BM_RecognizerLng(benchmark::State& state) { run(state, true); }
void BM_RecognizerKnnVelGate(benchmark::State& state) { run(state, false, true); }
void BM_RecognizerLngVelGate(benchmark::State& state) { run(state, true, true); }

BENCHMARK(BM_RecognizerKnn)->Args({256, 10})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RecognizerLng)->Args({256, 10})->Args({256, 20})->Args({64, 10})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RecognizerKnnVelGate)->Args({256, 10})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RecognizerLngVelGate)->Args({256, 10})->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
