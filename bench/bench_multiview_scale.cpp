// The multi-view 2D index at database scale: memory per entry, peak memory, build time, and
// one reconstruction and one 2D recognition against it. The size and the view grid come from
// the environment (`make bench` runs the default: 100,000 frames x 360 views, 36 M entries,
// about 2 GB as float32; 1M frames at 360 views needs 20.6 GB as float32 and 9.1 GB as int16,
// docs/multiview.md).
//
//   QM_MV_STORAGE=int16 QM_MV_FRAMES=1000000 ./build/bench/bench_multiview_scale
//
// QM_MV_FRAMES (default 100,000), QM_MV_AZ / QM_MV_EL (ViewGrid::parse; default the paper's
// 360 views), QM_MV_STORAGE (float32, the default: MultiViewIndex; int16: CompactMultiViewIndex,
// 16-bit codes with an exact re-rank, the same answers). Data: synthetic trials at 30 Hz (5 horses x walk,
// trot, horse14 markers, trial length chosen to give the frame count), built in memory with
// MultiViewIndex::build or CompactMultiViewIndex::build (the same code the CLI runs after loading a .qmdb).
// Query: trial 1 (H1 walk) seen at azimuth 45, elevation 20, its first 300 frames, its own trial excluded
// from the index. Counters: entries, index_GB (MultiViewIndex::memory_bytes), bytes_per_entry, poses_GB,
// peak_rss_GB (getrusage, the whole process including the generated motions; also after the build and after
// the reconstruction), build_s, knn256_ms (one 256-NN search of a query frame, single-threaded),
// exact_reads_per_query (int16: entries projected again per search), recon_fps (frames per second of
// reconstruct()), recon_cm (its head+hooves error), recog_walk (the fraction of the query's frames that
// recognize_2d's LNG voting labels walk), recog_fps.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <string>

#include "quadmotion/markerset.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"

namespace qr = quadmotion::reconstruction;
namespace qs = quadmotion::synth;

namespace {

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

double peak_rss_gb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) * 1024.0 / 1e9;  // ru_maxrss is in KiB on Linux
}

void bm_scale(benchmark::State& state) {
  const int64_t frames = std::stoll(env_or("QM_MV_FRAMES", "100000"));
  qs::SynthOptions so;
  so.fps = 30;
  const int64_t per_trial = (frames + so.horses * 2 - 1) / (so.horses * 2);
  so.trials = static_cast<int>(std::max<int64_t>(1, per_trial / 18000));  // at most 10 min per trial
  so.seconds = static_cast<double>(per_trial) / (so.trials * so.fps);
  std::vector<quadmotion::Motion> motions;
  for (int h = 0; h < so.horses; ++h)
    for (qs::Gait g : so.gaits)
      for (int t = 1; t <= so.trials; ++t) motions.push_back(qs::generate_trial(so, h, g, t).motion);
  const auto& set = quadmotion::builtin_markerset(so.markerset);
  qr::MultiViewOptions mo;
  mo.grid = qr::ViewGrid::parse(env_or("QM_MV_AZ", "0:10:350"), env_or("QM_MV_EL", "0:10:90"));
  const std::string storage = env_or("QM_MV_STORAGE", "float32");
  if (storage != "float32" && storage != "int16") {
    state.SkipWithError("QM_MV_STORAGE must be float32 or int16");
    return;
  }
  for (auto _ : state) {
    // float32: MultiViewIndex (entries as floats in its KnnIndex, a per-entry row map);
    // int16: CompactMultiViewIndex (16-bit codes, exact re-rank from the poses, no row map).
    std::optional<qr::MultiViewIndex> mv;
    std::optional<qr::CompactMultiViewIndex> compact;
    if (storage == "float32")
      mv = qr::MultiViewIndex::build(motions, set, mo);
    else
      compact = qr::CompactMultiViewIndex::build(motions, set, mo);
    const qr::MultiViewPrior& prior = mv ? mv->prior() : compact->prior();
    const size_t bytes = mv ? mv->memory_bytes() : compact->memory_bytes();
    const int64_t entries = prior.size();
    state.counters["db_frames"] = static_cast<double>(prior.poses().points.rows());
    state.counters["views"] = prior.grid().size();
    state.counters["entries"] = static_cast<double>(entries);
    state.counters["index_GB"] = static_cast<double>(bytes) / 1e9;
    state.counters["bytes_per_entry"] = static_cast<double>(bytes) / static_cast<double>(entries);
    state.counters["poses_GB"] = static_cast<double>(prior.poses().poses.size() * sizeof(float) +
                                                     prior.poses().points.values().size() * sizeof(float)) /
                                 1e9;
    state.counters["build_s"] = mv ? mv->build_seconds() : compact->build_seconds();
    state.counters["peak_rss_GB_after_build"] = peak_rss_gb();
    std::optional<qr::IndexNeighbours> float_source;
    if (mv) float_source.emplace(mv->index());
    const qr::NeighbourSource& source =
        mv ? static_cast<const qr::NeighbourSource&>(*float_source) : *compact;

    // The query: trial 1's first 300 frames at azimuth 45, elevation 20; its trial excluded
    // (the entries of trial 1 are its pseudo-trials, the first nv x rows entries).
    quadmotion::Motion query = motions[0];
    const int64_t keep = std::min<int64_t>(300, query.num_frames);
    query.xyz.resize(static_cast<size_t>(keep * query.num_markers() * 3));
    query.num_frames = keep;
    qr::SyntheticInputOptions si;
    si.view = {45, 20};
    const qr::Input2D input = qr::synthetic_input(query, set, si);
    quadmotion::index::RowRanges excluded;
    const auto& t1 = prior.poses().points.trials.front();
    excluded.add(0, t1.num_rows * prior.grid().size());

    // 256-NN latency: the query's frames one at a time, single-threaded.
    const quadmotion::features::FeatureMatrix q2d = qr::features_2d(input);
    std::vector<quadmotion::index::Neighbour> nn;
    int64_t searched = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int64_t f = 0; f < q2d.frames; ++f) {
      if (!q2d.valid[static_cast<size_t>(f)]) continue;
      if (mv)
        mv->index().knn(q2d.row(f), 256, nn, &excluded);
      else
        compact->index().knn(q2d.row(f), 256, nn, &excluded);
      ++searched;
    }
    const double knn_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.counters["knn256_ms"] = 1e3 * knn_s / static_cast<double>(std::max<int64_t>(searched, 1));
    if (compact)
      state.counters["exact_reads_per_query"] = static_cast<double>(compact->index().exact_reads()) /
                                                static_cast<double>(std::max<int64_t>(searched, 1));

    const qr::ReconstructionResult rec =
        qr::reconstruct(prior, source, input, qr::ReconstructionOptions{}, excluded);
    state.counters["recon_fps"] = static_cast<double>(rec.frames.size()) / rec.seconds;
    if (rec.errors.count("full")) state.counters["recon_cm"] = rec.errors.at("full").at("head+hooves");
    state.counters["peak_rss_GB_after_recon"] = peak_rss_gb();
    // Recognition from 2D (recognize_2d, the CLI's recogniser): its LNG needs a trial and frame
    // per entry, MultiViewIndex::entries() or, for the compact index, prior.entry_map() (8 B
    // per entry, built here).
    namespace rg = quadmotion::recognition;
    std::optional<quadmotion::features::RowMap> map;
    if (compact) map = prior.entry_map();
    const quadmotion::features::RowMap& entry_map = mv ? mv->entries() : *map;
    const qr::Recognition2DResult recog =
        qr::recognize_2d(prior, entry_map, source, input, qr::Recognition2DOptions{}, excluded);
    const auto summary = recog.result.summary(rg::Method::kLng);
    state.counters["recog_walk"] = summary.count("walk") ? summary.at("walk") : 0.0;
    state.counters["recog_fps"] = static_cast<double>(recog.result.frames.size()) / recog.result.seconds;
    state.counters["peak_rss_GB"] = peak_rss_gb();
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::RegisterBenchmark("multiview_scale", bm_scale)->Iterations(1)->Unit(benchmark::kSecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
