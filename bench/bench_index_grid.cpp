// kAuto against each of quadmotion's own methods over a grid of rows x k x dimension, and
// the threaded knn_batch against the single-query loop.
//
// grid/ROWS/dDIM/kK: one benchmark per cell. Every iteration runs the same 256 queries
// through each method in turn (kAuto, the scan, the kd-tree at the default leaf size,
// nanoflann leaf 16), so on a shared machine all methods see the same load; the counters
// are microseconds per query of each in its median iteration (thread CPU time; us_auto,
// us_brute, us_kdtree, us_nanoflann), the
// method kAuto chose (auto_is_tree) and auto_over_best = us_auto / min(us_brute, us_kdtree).
// Data: synthetic trials (5 horses x walk, trot, 30 Hz, trial length chosen to give the row
// count): dim 15 = pos features (F_M15), dim 30 = pos + vel, dim 10 = F_2D10 of the pos
// features at views spread over the paper's grid (the multi-view 2D index's entries).
// Queries: database rows plus 5 mm noise.
//
// batch/ROWS/kK/threadsT: 1,000 queries through knn_batch on T threads (T = 0: one per
// core) and through a loop of knn(), alternately in every iteration, both into result vectors
// that persist across iterations (the loop's knn(q, k, out), the batch's knn_batch(..., out));
// counters us_loop, us_batch (per 1,000 queries) and speedup = us_loop / us_batch.
//
// build/ROWS/...: the kd-tree build against nanoflann's on the same pos features, one after
// the other in every iteration (ms_kdtree, ms_nanoflann, ratio = kdtree / nanoflann).
//
//   bench_index_grid [--benchmark_filter=grid/9000]   QM_BENCH_LARGE=0 skips 1M+ rows.
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"

namespace qf = quadmotion::features;
namespace qi = quadmotion::index;
namespace qr = quadmotion::reconstruction;
namespace qs = quadmotion::synth;

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kQueries = 256;

// CPU seconds of the calling thread (single-threaded work) or of the whole process (work on
// several threads): on a machine shared with other jobs the wall clock also counts the time
// the scheduler gives to others.
double thread_cpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double process_cpu() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double wall() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

struct DataSet {
  std::vector<float> values;
  int64_t rows = 0;
  int dim = 0;
  std::vector<float> queries;  // kQueries x dim
};

// About `rows` rows of dimension 10, 15 or 30 (see the header).
DataSet make_data(int64_t rows, int dim) {
  qs::SynthOptions so;
  so.fps = 30;
  so.trials = 1;
  qf::FeatureOptions fo;
  fo.set = dim == 30 ? qf::FeatureSet::kPosVel : qf::FeatureSet::kPos;
  const int64_t per_trial = (rows + so.horses * 2 - 1) / (so.horses * 2);
  so.trials = static_cast<int>(std::max<int64_t>(1, per_trial / 1800));
  so.seconds = std::max(1.0, static_cast<double>(per_trial) / (so.trials * so.fps)) + 1.0;
  const auto& set = quadmotion::builtin_markerset(so.markerset);
  std::vector<float> feats;
  for (int h = 0; h < so.horses; ++h)
    for (qs::Gait g : so.gaits)
      for (int t = 1; t <= so.trials; ++t) {
        const auto trial = qs::generate_trial(so, h, g, t);
        const std::vector<quadmotion::Motion> one = {trial.motion};
        const auto part = qf::build_feature_database(one, set, fo);
        const int64_t n = std::min<int64_t>(per_trial, part.rows());
        feats.insert(feats.end(), part.values().begin(), part.values().begin() + n * part.dim());
      }
  DataSet d;
  d.dim = dim;
  const int src_dim = dim == 30 ? 30 : 15;
  const int64_t src_rows = static_cast<int64_t>(feats.size()) / src_dim;
  d.rows = std::min(rows, src_rows);
  if (dim == 10) {
    // Each frame at one view of the paper's grid, the views cycling through the grid.
    const qr::ViewGrid grid;
    d.values.resize(static_cast<size_t>(d.rows * 10));
    for (int64_t r = 0; r < d.rows; ++r)
      qr::project_f2d10(feats.data() + r * 15, grid.view(static_cast<int>((r * 37) % grid.size())),
                        d.values.data() + r * 10);
  } else {
    d.values.assign(feats.begin(), feats.begin() + d.rows * dim);
  }
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int64_t> pick(0, d.rows - 1);
  std::normal_distribution<float> noise(0.0f, 5.0f);
  for (int q = 0; q < kQueries; ++q) {
    const float* r = d.values.data() + pick(rng) * d.dim;
    for (int j = 0; j < d.dim; ++j) d.queries.push_back(r[j] + noise(rng));
  }
  return d;
}

const DataSet& data(int64_t rows, int dim) {
  static std::map<std::pair<int64_t, int>, std::unique_ptr<DataSet>> cache;
  auto& slot = cache[{rows, dim}];
  if (!slot) slot = std::make_unique<DataSet>(make_data(rows, dim));
  return *slot;
}

qi::IndexOptions with(qi::IndexMethod m, int leaf = qi::IndexOptions{}.leaf_size) {
  qi::IndexOptions o;
  o.method = m;
  o.leaf_size = leaf;
  return o;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// CPU seconds of this thread for all queries through one index.
double run_queries(const qi::KnnIndex& index, const DataSet& d, int k, std::vector<qi::Neighbour>& out) {
  const double t0 = thread_cpu();
  for (int q = 0; q < kQueries; ++q) {
    index.knn(d.queries.data() + q * d.dim, k, out);
    benchmark::DoNotOptimize(out.data());
  }
  return thread_cpu() - t0;
}

void bm_grid(benchmark::State& state, int64_t rows, int dim, int k) {
  const DataSet& d = data(rows, dim);
  const qi::KnnIndex autom(d.values.data(), d.rows, d.dim, with(qi::IndexMethod::kAuto));
  const qi::KnnIndex brute(d.values.data(), d.rows, d.dim, with(qi::IndexMethod::kBruteForce));
  const qi::KnnIndex tree(d.values.data(), d.rows, d.dim, with(qi::IndexMethod::kKdTree));
  const qi::KnnIndex nano(d.values.data(), d.rows, d.dim, with(qi::IndexMethod::kNanoflann, 16));
  std::vector<qi::Neighbour> out;
  std::vector<double> s_auto, s_brute, s_tree, s_nano;
  for (auto _ : state) {
    s_auto.push_back(run_queries(autom, d, k, out));
    s_brute.push_back(run_queries(brute, d, k, out));
    s_tree.push_back(run_queries(tree, d, k, out));
    s_nano.push_back(run_queries(nano, d, k, out));
  }
  // The median iteration of each method: one iteration that another process's burst slowed
  // (its caches evicted) moves a sum, not the median (a 1,000 x 30, k = 1024 cell read 2.08x
  // once with sums and 1.03-1.05x in three repetitions).
  const double t_auto = median(s_auto), t_brute = median(s_brute), t_tree = median(s_tree),
               t_nano = median(s_nano);
  const double n = kQueries / 1e6;
  state.counters["rows"] = static_cast<double>(d.rows);
  state.counters["us_auto"] = t_auto / n;
  state.counters["us_brute"] = t_brute / n;
  state.counters["us_kdtree"] = t_tree / n;
  state.counters["us_nanoflann"] = t_nano / n;
  state.counters["auto_is_tree"] = autom.method_for(k) == qi::IndexMethod::kKdTree ? 1 : 0;
  state.counters["auto_over_best"] = t_auto / std::min(t_brute, t_tree);
}

void bm_batch(benchmark::State& state, int64_t rows, int k, int threads) {
  const DataSet& d = data(rows, 15);
  const qi::KnnIndex index(d.values.data(), d.rows, d.dim);
  constexpr int kBatch = 1000;
  std::vector<float> queries;
  for (int i = 0; i < kBatch; ++i)
    queries.insert(queries.end(), d.queries.begin() + (i % kQueries) * d.dim,
                   d.queries.begin() + (i % kQueries + 1) * d.dim);
  std::vector<std::vector<qi::Neighbour>> loop(kBatch), batch;  // both reuse their results' storage
  double w_loop = 0, w_batch = 0, c_loop = 0, c_batch = 0;
  for (auto _ : state) {
    double w0 = wall(), c0 = process_cpu();
    for (int i = 0; i < kBatch; ++i) index.knn(queries.data() + i * d.dim, k, loop[static_cast<size_t>(i)]);
    w_loop += wall() - w0;
    c_loop += process_cpu() - c0;
    w0 = wall();
    c0 = process_cpu();
    index.knn_batch(queries.data(), kBatch, k, batch, nullptr, threads);
    w_batch += wall() - w0;
    c_batch += process_cpu() - c0;
    benchmark::DoNotOptimize(batch.data());
  }
  const double n = static_cast<double>(state.iterations()) / 1e3;
  state.counters["rows"] = static_cast<double>(d.rows);
  state.counters["ms_loop"] = w_loop / n;
  state.counters["ms_batch"] = w_batch / n;
  state.counters["cpu_ms_loop"] = c_loop / n;
  state.counters["cpu_ms_batch"] = c_batch / n;
  state.counters["speedup"] = w_loop / w_batch;
}

void bm_build(benchmark::State& state, int64_t rows, int leaf) {
  const DataSet& d = data(rows, 15);
  double w_tree = 0, w_nano = 0, c_tree = 0, c_nano = 0;
  for (auto _ : state) {
    double w0 = wall(), c0 = process_cpu();
    {
      const qi::KnnIndex tree(d.values.data(), d.rows, d.dim, with(qi::IndexMethod::kKdTree, leaf));
      benchmark::DoNotOptimize(tree.rows());
    }
    w_tree += wall() - w0;
    c_tree += process_cpu() - c0;
    w0 = wall();
    c0 = process_cpu();
    {
      const qi::KnnIndex nano(d.values.data(), d.rows, d.dim, with(qi::IndexMethod::kNanoflann, 16));
      benchmark::DoNotOptimize(nano.rows());
    }
    w_nano += wall() - w0;
    c_nano += process_cpu() - c0;
  }
  const double n = static_cast<double>(state.iterations()) / 1e3;
  state.counters["rows"] = static_cast<double>(d.rows);
  state.counters["ms_kdtree"] = w_tree / n;
  state.counters["ms_nanoflann"] = w_nano / n;
  state.counters["cpu_ms_kdtree"] = c_tree / n;
  state.counters["cpu_ms_nanoflann"] = c_nano / n;
  state.counters["ratio"] = w_tree / w_nano;
  state.counters["cpu_ratio"] = c_tree / c_nano;
}

}  // namespace

int main(int argc, char** argv) {
  const char* large_env = std::getenv("QM_BENCH_LARGE");
  const bool large = !large_env || std::string(large_env) != "0";
  std::vector<int64_t> grid_rows = {1000, 4000, 9000, 36000, 131072, 524288};
  if (large) grid_rows.push_back(2000000);
  for (int64_t rows : grid_rows)
    for (int dim : {10, 15, 30})
      for (int k : {1, 16, 64, 256, 1024}) {
        const std::string name =
            "grid/" + std::to_string(rows) + "/d" + std::to_string(dim) + "/k" + std::to_string(k);
        benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& s) { bm_grid(s, rows, dim, k); })
            ->Unit(benchmark::kMillisecond)
            ->MinTime(0.2);
      }
  for (int64_t rows : {9000, 131072, 1000000})
    for (int k : {16, 256})
      for (int threads : {1, 2, 0}) {
        const std::string name =
            "batch/" + std::to_string(rows) + "/k" + std::to_string(k) + "/threads" + std::to_string(threads);
        benchmark::RegisterBenchmark(name.c_str(),
                                     [=](benchmark::State& s) { bm_batch(s, rows, k, threads); })
            ->Unit(benchmark::kMillisecond)
            ->MinTime(0.5);
      }
  std::vector<int64_t> build_rows = {9000, 131072, 1000000};
  if (large) build_rows.push_back(3240000);
  for (int64_t rows : build_rows)
    for (int leaf : {16, 64}) {
      const std::string name = "build/" + std::to_string(rows) + "/leaf" + std::to_string(leaf);
      benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& s) { bm_build(s, rows, leaf); })
          ->Unit(benchmark::kMillisecond)
          ->MinTime(rows >= 1000000 ? 2.0 : 0.5);
    }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
