// 256-NN pose search: quadmotion's index (auto, kd-tree at several leaf sizes, SIMD brute
// force) against peers installed from Debian on the same data, single-threaded:
//   scan    a plain brute-force scan (all distances, nth_element, sort)
//   flann   FLANN 1.9 KDTreeSingleIndex, exact (checks unlimited)
//   faiss   FAISS 1.7 IndexFlatL2 (exhaustive, BLAS-free path for one query)
//   hnsw    hnswlib HNSW (M 16, ef_construction 200, ef 512): approximate, recall reported
// Data: pos features of the synthetic default (5 horses x walk, trot x 3 trials x 10 s,
// generated at 120 Hz, resampled to 30 Hz: 9,000 frames x 15) and 1M / 10M frames of
// synthetic features (generated at 30 Hz). Queries: 256 database rows plus 5 mm noise.
// Each data set is built once per process (the first benchmark that needs it).
//
// Also the scan against the kd-tree at 36,000, 65,536 and 131,072 frames at k = 256 (kAuto's
// rule by rows, k and dimension comes from the finer grid of bench_index_grid).
//
//   bench_index [--benchmark_filter=9k]  QM_BENCH_LARGE=0 skips the 1M and 10M sets.
#include <benchmark/benchmark.h>
#include <faiss/IndexFlat.h>
#include <hnswlib/hnswlib.h>
#include <omp.h>

#include <algorithm>
#include <cstdlib>
#include <flann/flann.hpp>
#include <map>
#include <memory>
#include <random>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/synth.hpp"

namespace qf = quadmotion::features;
namespace qi = quadmotion::index;
namespace qs = quadmotion::synth;

namespace {

constexpr int kK = 256;
constexpr int kQueries = 256;

struct DataSet {
  std::vector<float> values;  // rows x 15
  int64_t rows = 0;
  int dim = qf::kFeatureDim;
  std::vector<float> queries;  // kQueries x dim
};

// Synthetic features of about `frames` rows. 0 = the synthetic default at 30 Hz.
DataSet make_data(int64_t frames) {
  qs::SynthOptions so;
  qf::FeatureOptions fo;
  fo.set = qf::FeatureSet::kPos;
  if (frames == 0) {
    fo.fps = 30;  // generated at 120 Hz, resampled like `--fps 30`
  } else {
    so.fps = 30;
    so.seconds = 60;
    so.trials = static_cast<int>((frames + so.horses * 2 * 1800 - 1) / (so.horses * 2 * 1800));
  }
  const auto& set = quadmotion::builtin_markerset(so.markerset);
  std::vector<float> values;
  values.reserve(static_cast<size_t>(so.total_frames() * 15 / (frames == 0 ? 4 : 1) + 64));
  for (int h = 0; h < so.horses; ++h)
    for (qs::Gait g : so.gaits)
      for (int t = 1; t <= so.trials; ++t) {
        const auto trial = qs::generate_trial(so, h, g, t);
        const std::vector<quadmotion::Motion> one = {trial.motion};
        const auto part = qf::build_feature_database(one, set, fo);
        values.insert(values.end(), part.values().begin(), part.values().end());
      }
  DataSet d;
  d.values = std::move(values);
  d.rows = static_cast<int64_t>(d.values.size()) / d.dim;
  if (frames > 0 && d.rows > frames) {
    d.rows = frames;
    d.values.resize(static_cast<size_t>(frames * d.dim));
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

const DataSet& data(int64_t frames) {
  static std::map<int64_t, std::unique_ptr<DataSet>> cache;
  auto& slot = cache[frames];
  if (!slot) slot = std::make_unique<DataSet>(make_data(frames));
  return *slot;
}

std::string label(int64_t frames) {
  return frames == 0 ? "9k" : frames == 1000000 ? "1M" : frames == 10000000 ? "10M" : std::to_string(frames);
}

// ---- the peers, each with build() and query() ----

struct QuadmotionPeer {
  qi::IndexOptions options;
  std::shared_ptr<qi::KnnIndex> index;
  std::vector<qi::Neighbour> out;
  void build(const DataSet& d) {
    index = std::make_shared<qi::KnnIndex>(d.values.data(), d.rows, d.dim, options);
  }
  int64_t query(const float* q) {
    index->knn(q, kK, out);
    return out.back().row;
  }
  size_t bytes() const { return index->memory_bytes(); }
};

struct ScanPeer {
  const DataSet* d = nullptr;
  std::vector<std::pair<float, int64_t>> all;
  void build(const DataSet& data) { d = &data; }
  int64_t query(const float* q) {
    all.resize(static_cast<size_t>(d->rows));
    for (int64_t r = 0; r < d->rows; ++r) {
      const float* p = d->values.data() + r * d->dim;
      float s = 0;
      for (int j = 0; j < d->dim; ++j) s += (q[j] - p[j]) * (q[j] - p[j]);
      all[static_cast<size_t>(r)] = {s, r};
    }
    const size_t k = std::min<size_t>(kK, all.size());
    std::nth_element(all.begin(), all.begin() + static_cast<long>(k) - 1, all.end());
    std::sort(all.begin(), all.begin() + static_cast<long>(k));
    return all[k - 1].second;
  }
  size_t bytes() const { return static_cast<size_t>(d->rows) * sizeof(all[0]); }
};

struct FlannPeer {
  std::shared_ptr<flann::Index<flann::L2<float>>> index;
  std::vector<size_t> idx = std::vector<size_t>(kK);
  std::vector<float> dist = std::vector<float>(kK);
  int dim = 0;
  void build(const DataSet& d) {
    dim = d.dim;
    flann::Matrix<float> m(const_cast<float*>(d.values.data()), static_cast<size_t>(d.rows),
                           static_cast<size_t>(d.dim));
    index = std::make_shared<flann::Index<flann::L2<float>>>(m, flann::KDTreeSingleIndexParams(10));
    index->buildIndex();
  }
  int64_t query(const float* q) {
    flann::Matrix<float> qm(const_cast<float*>(q), 1, static_cast<size_t>(dim));
    flann::Matrix<size_t> im(idx.data(), 1, kK);
    flann::Matrix<float> dm(dist.data(), 1, kK);
    flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
    sp.cores = 1;
    index->knnSearch(qm, im, dm, kK, sp);
    return static_cast<int64_t>(idx[kK - 1]);
  }
  size_t bytes() const { return index->usedMemory(); }
};

struct FaissPeer {
  std::shared_ptr<faiss::IndexFlatL2> index;
  std::vector<faiss::Index::idx_t> idx = std::vector<faiss::Index::idx_t>(kK);
  std::vector<float> dist = std::vector<float>(kK);
  void build(const DataSet& d) {
    index = std::make_shared<faiss::IndexFlatL2>(d.dim);
    index->add(d.rows, d.values.data());
  }
  int64_t query(const float* q) {
    index->search(1, q, kK, dist.data(), idx.data());
    return idx[kK - 1];
  }
  size_t bytes() const { return static_cast<size_t>(index->ntotal) * index->d * sizeof(float); }
};

struct HnswPeer {
  std::shared_ptr<hnswlib::L2Space> space;
  std::shared_ptr<hnswlib::HierarchicalNSW<float>> index;
  void build(const DataSet& d) {
    space = std::make_shared<hnswlib::L2Space>(d.dim);
    index = std::make_shared<hnswlib::HierarchicalNSW<float>>(space.get(), d.rows, 16, 200);
    for (int64_t r = 0; r < d.rows; ++r) index->addPoint(d.values.data() + r * d.dim, static_cast<size_t>(r));
    index->setEf(512);
  }
  int64_t query(const float* q) {
    auto res = index->searchKnn(q, kK);
    return static_cast<int64_t>(res.top().second);
  }
  // Fraction of the exact 256 nearest rows it returns, over all queries.
  double recall(const DataSet& d) {
    int64_t hit = 0, total = 0;
    for (int i = 0; i < kQueries; ++i) {
      const float* q = d.queries.data() + i * d.dim;
      const auto exact = qi::brute_force_knn(d.values.data(), d.rows, d.dim, q, kK);
      auto res = index->searchKnn(q, kK);
      std::vector<int64_t> got;
      while (!res.empty()) {
        got.push_back(static_cast<int64_t>(res.top().second));
        res.pop();
      }
      std::sort(got.begin(), got.end());
      for (const auto& n : exact) hit += std::binary_search(got.begin(), got.end(), n.row);
      total += static_cast<int64_t>(exact.size());
    }
    return static_cast<double>(hit) / static_cast<double>(total);
  }
  size_t bytes() const {
    return index->max_elements_ * index->size_data_per_element_ + index->max_elements_ * sizeof(void*);
  }
};

template <class Peer>
void bm_build(benchmark::State& state, int64_t frames, Peer proto) {
  const DataSet& d = data(frames);
  size_t bytes = 0;
  for (auto _ : state) {
    Peer p = proto;
    p.build(d);
    bytes = p.bytes();
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["rows"] = static_cast<double>(d.rows);
  state.counters["index_MB"] = static_cast<double>(bytes) / 1e6;
}

template <class Peer>
void bm_query(benchmark::State& state, int64_t frames, Peer proto) {
  const DataSet& d = data(frames);
  Peer p = proto;
  p.build(d);
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.query(d.queries.data() + (i % kQueries) * d.dim));
    ++i;
  }
  state.counters["rows"] = static_cast<double>(d.rows);
  state.counters["index_MB"] = static_cast<double>(p.bytes()) / 1e6;
  if constexpr (std::is_same_v<Peer, HnswPeer>) state.counters["recall"] = p.recall(d);
}

QuadmotionPeer qm(qi::IndexMethod m, int leaf = 16) {
  QuadmotionPeer p;
  p.options.method = m;
  p.options.leaf_size = leaf;
  return p;
}

// Where the scan and the kd-tree cross at k = 256: both at a few
// sizes between the paper's two databases (9,000 and 36,000 frames) and 1M.
void register_crossover(int64_t frames) {
  const std::string n = label(frames);
  std::vector<std::pair<std::string, QuadmotionPeer>> ours = {
      {"quadmotion_brute", qm(qi::IndexMethod::kBruteForce)}};
  for (int leaf : {16, 32, 64})
    ours.push_back({"quadmotion_kdtree_leaf" + std::to_string(leaf), qm(qi::IndexMethod::kKdTree, leaf)});
  for (const auto& [name, peer] : ours) {
    auto* b = benchmark::RegisterBenchmark(("query256/" + n + "/" + name).c_str(),
                                           [=](benchmark::State& s) { bm_query(s, frames, peer); });
    b->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);
  }
}

void register_all(int64_t frames) {
  const std::string n = label(frames);
  const bool large = frames >= 1000000;
  auto reg = [&](const std::string& name, auto fn) {
    auto* b = benchmark::RegisterBenchmark(name.c_str(), fn);
    b->Unit(benchmark::kMicrosecond);
    if (large && name.rfind("build", 0) == 0) b->Iterations(1);
    if (!large) b->Repetitions(5)->ReportAggregatesOnly(true);
    return b;
  };
  struct Named {
    std::string name;
    QuadmotionPeer peer;
  };
  std::vector<Named> ours = {{"quadmotion_auto", qm(qi::IndexMethod::kAuto)},
                             {"quadmotion_brute", qm(qi::IndexMethod::kBruteForce)}};
  for (int leaf : {16, 32, 64})
    ours.push_back({"quadmotion_kdtree_leaf" + std::to_string(leaf), qm(qi::IndexMethod::kKdTree, leaf)});
  // nanoflann 1.4.3 (Debian) as our index uses it for IndexMethod::kNanoflann: leaf-ordered copy.
  for (int leaf : {10, 16})
    ours.push_back({"nanoflann_leaf" + std::to_string(leaf), qm(qi::IndexMethod::kNanoflann, leaf)});
  for (const auto& o : ours) {
    if (large && o.name == "quadmotion_brute") continue;  // same as the scan peers, 10x slower than the tree
    reg("build/" + n + "/" + o.name, [=](benchmark::State& s) { bm_build(s, frames, o.peer); });
    reg("query256/" + n + "/" + o.name, [=](benchmark::State& s) { bm_query(s, frames, o.peer); });
  }
  reg("build/" + n + "/flann_kdtree_single", [=](benchmark::State& s) { bm_build(s, frames, FlannPeer{}); });
  reg("query256/" + n + "/flann_kdtree_single",
      [=](benchmark::State& s) { bm_query(s, frames, FlannPeer{}); });
  reg("build/" + n + "/faiss_flat_l2", [=](benchmark::State& s) { bm_build(s, frames, FaissPeer{}); });
  reg("query256/" + n + "/faiss_flat_l2", [=](benchmark::State& s) { bm_query(s, frames, FaissPeer{}); });
  reg("query256/" + n + "/plain_scan", [=](benchmark::State& s) { bm_query(s, frames, ScanPeer{}); });
  if (!large) {  // an HNSW build over 1M+ points takes many minutes single-threaded
    reg("build/" + n + "/hnswlib", [=](benchmark::State& s) { bm_build(s, frames, HnswPeer{}); });
    reg("query256/" + n + "/hnswlib", [=](benchmark::State& s) { bm_query(s, frames, HnswPeer{}); });
  }
}

}  // namespace

int main(int argc, char** argv) {
  omp_set_num_threads(1);  // FAISS: single thread like everyone else
  register_all(0);
  for (int64_t frames : {36000, 65536, 131072}) register_crossover(frames);
  const char* large = std::getenv("QM_BENCH_LARGE");
  if (!large || std::string(large) != "0") {
    register_all(1000000);
    register_all(10000000);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
