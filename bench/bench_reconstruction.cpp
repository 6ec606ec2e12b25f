// The multi-view 2D index of the synthetic default (5 horses x walk, trot x 3 trials x 10 s,
// generated at 120 Hz, resampled to 30 Hz: 9,000 frames) at the default 360 views = 3.24 M
// entries of F_2D10 (10 floats), single-threaded:
//   build/mv_index          MultiViewIndex::build on the 30 Hz motions (poses, projection
//                           of every (frame, view), kd-tree); counters: entries, memory
//                           beyond the raw features and the ratio memory / raw features
//   query256/mv_index       256-NN of a query (an entry plus 5 mm noise) in the index
//   query256/knn_leafN      KnnIndex (kd-tree) at other leaf sizes on the same entries
//   build|query256/flann_*  FLANN 1.9 KDTreeSingleIndex, exact, leaf 10 and 32
//   build|query256/faiss    FAISS 1.7 IndexFlatL2 (exhaustive)
//   query256/plain_scan     every distance, nth_element, sort
//   reconstruct/k64         Reconstructor::push per frame (k = 64, the view refined), a
//                           trial at azimuth 90 excluded from its own search; trunk:1 with
//                           the root and heading points (the default), trunk:0 five points
// The peers are the ones of bench_index.cpp (same construction and query code) on the
// index's own entries.
#include <benchmark/benchmark.h>
#include <faiss/IndexFlat.h>
#include <omp.h>

#include <algorithm>
#include <flann/flann.hpp>
#include <memory>
#include <random>

#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"

namespace qi = quadmotion::index;
namespace qr = quadmotion::reconstruction;
namespace qs = quadmotion::synth;

namespace {

constexpr int kK = 256;
constexpr int kQueries = 256;

struct Setup {
  std::vector<quadmotion::Motion> motions;  // at 30 Hz
  quadmotion::MarkerSet set;
  qr::MultiViewIndex mv;
  std::vector<float> queries;  // kQueries x 10
  std::vector<float> values;   // the entries, rows x 10 (for the peers and the bare trees)
};

const Setup& setup() {
  static const std::unique_ptr<Setup> s = [] {
    auto out = std::make_unique<Setup>();
    qs::SynthOptions so;
    out->set = quadmotion::builtin_markerset(so.markerset);
    quadmotion::prepare::ResampleOptions ro;
    ro.target_fps = 30;
    for (int h = 0; h < so.horses; ++h)
      for (qs::Gait g : so.gaits)
        for (int t = 1; t <= so.trials; ++t)
          out->motions.push_back(quadmotion::prepare::resample(qs::generate_trial(so, h, g, t).motion, ro));
    qr::MultiViewOptions mo;
    mo.fps = 0;  // already at 30 Hz
    out->mv = qr::MultiViewIndex::build(out->motions, out->set, mo);
    std::mt19937_64 rng(7);
    std::uniform_int_distribution<int64_t> pick(0, out->mv.size() - 1);
    std::normal_distribution<float> noise(0.0f, 5.0f);
    for (int q = 0; q < kQueries; ++q) {
      const auto r = out->mv.entry(pick(rng));
      for (int j = 0; j < qr::kDim2D; ++j) out->queries.push_back(r[static_cast<size_t>(j)] + noise(rng));
    }
    // The peers and the bare trees get the entries as one row-major array (the multi-view
    // index itself keeps them only inside its KnnIndex).
    out->values.resize(static_cast<size_t>(out->mv.size()) * qr::kDim2D);
    for (int64_t r = 0; r < out->mv.size(); ++r)
      out->mv.index().point(r, out->values.data() + r * qr::kDim2D);
    return out;
  }();
  return *s;
}

const float* entries() { return setup().values.data(); }
int64_t rows() { return setup().mv.size(); }
double raw_bytes() { return static_cast<double>(rows()) * qr::kDim2D * sizeof(float); }

void bm_build_mv(benchmark::State& state) {
  const Setup& s = setup();
  size_t bytes = 0;
  for (auto _ : state) {
    qr::MultiViewOptions mo;
    mo.fps = 0;
    qr::MultiViewIndex mv = qr::MultiViewIndex::build(s.motions, s.set, mo);
    bytes = mv.memory_bytes();
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["entries"] = static_cast<double>(rows());
  state.counters["raw_MB"] = raw_bytes() / 1e6;
  state.counters["extra_MB"] = (static_cast<double>(bytes) - raw_bytes()) / 1e6;
  state.counters["ratio"] = static_cast<double>(bytes) / raw_bytes();
}

void bm_build_tree(benchmark::State& state, int leaf, qi::IndexMethod method) {
  for (auto _ : state) {
    qi::IndexOptions o;
    o.method = method;
    o.leaf_size = leaf;
    qi::KnnIndex index(entries(), rows(), qr::kDim2D, o);
    benchmark::DoNotOptimize(index.memory_bytes());
    state.counters["index_MB"] = static_cast<double>(index.memory_bytes()) / 1e6;
  }
}

void bm_query_mv(benchmark::State& state) {
  const Setup& s = setup();
  std::vector<qi::Neighbour> out;
  int i = 0;
  for (auto _ : state) {
    s.mv.index().knn(s.queries.data() + (i++ % kQueries) * qr::kDim2D, kK, out);
    benchmark::DoNotOptimize(out.back().row);
  }
  state.counters["leaf"] = s.mv.options().index.leaf_size;
}

void bm_query_tree(benchmark::State& state, int leaf, qi::IndexMethod method) {
  const Setup& s = setup();
  qi::IndexOptions o;
  o.method = method;
  o.leaf_size = leaf;
  const qi::KnnIndex index(entries(), rows(), qr::kDim2D, o);
  std::vector<qi::Neighbour> out;
  int i = 0;
  for (auto _ : state) {
    index.knn(s.queries.data() + (i++ % kQueries) * qr::kDim2D, kK, out);
    benchmark::DoNotOptimize(out.back().row);
  }
}

// ---- peers (as in bench_index.cpp) ----

std::shared_ptr<flann::Index<flann::L2<float>>> flann_build(int leaf) {
  flann::Matrix<float> m(const_cast<float*>(entries()), static_cast<size_t>(rows()), qr::kDim2D);
  auto index = std::make_shared<flann::Index<flann::L2<float>>>(m, flann::KDTreeSingleIndexParams(leaf));
  index->buildIndex();
  return index;
}

void bm_build_flann(benchmark::State& state, int leaf) {
  for (auto _ : state) {
    auto index = flann_build(leaf);
    state.counters["index_MB"] = static_cast<double>(index->usedMemory()) / 1e6;
  }
}

void bm_query_flann(benchmark::State& state, int leaf) {
  const Setup& s = setup();
  auto index = flann_build(leaf);
  std::vector<size_t> idx(kK);
  std::vector<float> dist(kK);
  int i = 0;
  for (auto _ : state) {
    flann::Matrix<float> qm(const_cast<float*>(s.queries.data() + (i++ % kQueries) * qr::kDim2D), 1,
                            qr::kDim2D);
    flann::Matrix<size_t> im(idx.data(), 1, kK);
    flann::Matrix<float> dm(dist.data(), 1, kK);
    flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
    sp.cores = 1;
    index->knnSearch(qm, im, dm, kK, sp);
    benchmark::DoNotOptimize(idx[kK - 1]);
  }
}

void bm_build_faiss(benchmark::State& state) {
  for (auto _ : state) {
    faiss::IndexFlatL2 index(qr::kDim2D);
    index.add(rows(), entries());
    benchmark::DoNotOptimize(index.ntotal);
  }
}

void bm_query_faiss(benchmark::State& state) {
  const Setup& s = setup();
  faiss::IndexFlatL2 index(qr::kDim2D);
  index.add(rows(), entries());
  std::vector<faiss::Index::idx_t> idx(kK);
  std::vector<float> dist(kK);
  int i = 0;
  for (auto _ : state) {
    index.search(1, s.queries.data() + (i++ % kQueries) * qr::kDim2D, kK, dist.data(), idx.data());
    benchmark::DoNotOptimize(idx[kK - 1]);
  }
}

void bm_query_scan(benchmark::State& state) {
  const Setup& s = setup();
  std::vector<std::pair<float, int64_t>> all(static_cast<size_t>(rows()));
  int i = 0;
  for (auto _ : state) {
    const float* q = s.queries.data() + (i++ % kQueries) * qr::kDim2D;
    for (int64_t r = 0; r < rows(); ++r) {
      const float* p = entries() + r * qr::kDim2D;
      float d = 0;
      for (int j = 0; j < qr::kDim2D; ++j) d += (q[j] - p[j]) * (q[j] - p[j]);
      all[static_cast<size_t>(r)] = {d, r};
    }
    std::nth_element(all.begin(), all.begin() + kK - 1, all.end());
    std::sort(all.begin(), all.begin() + kK);
    benchmark::DoNotOptimize(all[kK - 1].second);
  }
}

// state.range(0): 1 = with the trunk points (the default input), 0 = the five points only.
void bm_reconstruct(benchmark::State& state) {
  const Setup& s = setup();
  const bool trunk = state.range(0) != 0;
  qr::SyntheticInputOptions so;
  so.view = {90, 0};
  so.fps = 0;
  const qr::Input2D in = qr::synthetic_input(s.motions[0], s.set, so);
  const auto excluded = quadmotion::retrieval::excluded_rows(
      s.mv.entries(), quadmotion::retrieval::Exclude::kSameTrial, {1, "", ""});
  qr::ReconstructionOptions ro;
  ro.k = 64;
  try {
    qr::Reconstructor rec(s.mv, ro, excluded);
    int64_t f = 0, frames = 0;
    for (auto _ : state) {
      benchmark::DoNotOptimize(rec.push(in.frame(f), trunk ? in.trunk_frame(f) : nullptr).e_control);
      if (++f == in.frames) {
        f = 0;
        rec.reset();
      }
      ++frames;
    }
    state.counters["frames_per_s"] =
        benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
}

void reg(const char* name, std::function<void(benchmark::State&)> fn, bool build = false) {
  auto* b = benchmark::RegisterBenchmark(name, fn);
  b->Unit(benchmark::kMillisecond);
  // Builds use threads (the projections, the top levels of the tree): CPU is the process total.
  if (build)
    b->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true)->MeasureProcessCPUTime()->UseRealTime();
}

}  // namespace

int main(int argc, char** argv) {
  omp_set_num_threads(1);  // FAISS single-threaded like everyone else
  reg("build/3.24M/mv_index", bm_build_mv, true);
  // Ours (kKdTree) at leaf 16, 32 and 64; nanoflann 1.4.3 (kNanoflann) at leaf 10 and 16.
  struct Variant {
    const char* name;
    qi::IndexMethod method;
    int leaf;
  };
  static const Variant variants[] = {{"knn_kdtree_leaf16", qi::IndexMethod::kKdTree, 16},
                                     {"knn_kdtree_leaf32", qi::IndexMethod::kKdTree, 32},
                                     {"knn_kdtree_leaf64", qi::IndexMethod::kKdTree, 64},
                                     {"nanoflann_leaf10", qi::IndexMethod::kNanoflann, 10},
                                     {"nanoflann_leaf16", qi::IndexMethod::kNanoflann, 16}};
  static std::vector<std::string> names;
  names.reserve(2 * std::size(variants));
  for (const Variant& v : variants) {
    names.push_back(std::string("build/3.24M/") + v.name);
    reg(
        names.back().c_str(), [v](benchmark::State& s) { bm_build_tree(s, v.leaf, v.method); }, true);
    names.push_back(std::string("query256/3.24M/") + v.name);
    reg(names.back().c_str(), [v](benchmark::State& s) { bm_query_tree(s, v.leaf, v.method); });
  }
  reg("query256/3.24M/mv_index", bm_query_mv);
  for (int leaf : {10, 32}) {
    static std::string flann_names[2][2];
    const int i = leaf == 10 ? 0 : 1;
    flann_names[i][0] = "build/3.24M/flann_kdtree_single_leaf" + std::to_string(leaf);
    flann_names[i][1] = "query256/3.24M/flann_kdtree_single_leaf" + std::to_string(leaf);
    reg(
        flann_names[i][0].c_str(), [leaf](benchmark::State& s) { bm_build_flann(s, leaf); }, true);
    reg(flann_names[i][1].c_str(), [leaf](benchmark::State& s) { bm_query_flann(s, leaf); });
  }
  reg("build/3.24M/faiss_flat_l2", bm_build_faiss, true);
  reg("query256/3.24M/faiss_flat_l2", bm_query_faiss);
  reg("query256/3.24M/plain_scan", bm_query_scan);
  benchmark::RegisterBenchmark("reconstruct/k64", bm_reconstruct)
      ->ArgName("trunk")
      ->Arg(1)
      ->Arg(0)
      ->Unit(benchmark::kMicrosecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
