// The multi-view 2D index at database scale: memory per entry, peak memory, build time, and
// one reconstruction and one 2D recognition against it. The size and the view grid come from
// the environment (`make bench` runs the default: 100,000 frames x 360 views, 36 M entries,
// about 2 GB; 1M frames at 360 views needs more memory than this 24 GB machine has).
//
//   QM_MV_FRAMES=1000000 QM_MV_AZ=0:10:350 QM_MV_EL=0:10:40 ./build/bench/bench_multiview_scale
//
// QM_MV_FRAMES (default 100,000), QM_MV_AZ / QM_MV_EL (ViewGrid::parse; default the paper's
// 360 views). Data: synthetic trials at 30 Hz (5 horses x walk, trot, horse14 markers, trial
// length chosen to give the frame count), built in memory with MultiViewIndex::build (the
// same code the CLI runs after loading a .qmdb). Query: trial 1 (H1 walk) seen at azimuth 45,
// elevation 20, its first 300 frames, its own trial excluded from the index. Counters:
// entries, index_GB (MultiViewIndex::memory_bytes), bytes_per_entry, poses_GB, peak_rss_GB
// (getrusage, the whole process including the generated motions), build_s, recon_fps
// (frames per second of reconstruct()), recon_cm (its head+hooves error), recog_walk (the
// fraction of the query's frames that LNG voting from 2D labels walk).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdlib>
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
  for (auto _ : state) {
    const qr::MultiViewIndex mv = qr::MultiViewIndex::build(motions, set, mo);
    state.counters["db_frames"] = static_cast<double>(mv.poses().points.rows());
    state.counters["views"] = mv.grid().size();
    state.counters["entries"] = static_cast<double>(mv.size());
    state.counters["index_GB"] = static_cast<double>(mv.memory_bytes()) / 1e9;
    state.counters["bytes_per_entry"] =
        static_cast<double>(mv.memory_bytes()) / static_cast<double>(mv.size());
    state.counters["poses_GB"] = static_cast<double>(mv.poses().poses.size() * sizeof(float) +
                                                     mv.poses().points.values().size() * sizeof(float)) /
                                 1e9;
    state.counters["build_s"] = mv.build_seconds();
    state.counters["peak_rss_GB_after_build"] = peak_rss_gb();

    // The query: trial 1's first 300 frames at azimuth 45, elevation 20; its trial excluded.
    quadmotion::Motion query = motions[0];
    const int64_t keep = std::min<int64_t>(300, query.num_frames);
    query.xyz.resize(static_cast<size_t>(keep * query.num_markers() * 3));
    query.num_frames = keep;
    qr::SyntheticInputOptions si;
    si.view = {45, 20};
    const qr::Input2D input = qr::synthetic_input(query, set, si);
    quadmotion::index::RowRanges excluded;
    for (const auto& t : mv.entries().trials)
      if (t.id == 1) excluded.add(t.first_row, t.first_row + t.num_rows);
    const qr::ReconstructionResult rec = qr::reconstruct(mv, input, qr::ReconstructionOptions{}, excluded);
    state.counters["recon_fps"] = static_cast<double>(rec.frames.size()) / rec.seconds;
    if (rec.errors.count("full")) state.counters["recon_cm"] = rec.errors.at("full").at("head+hooves");
    namespace rg = quadmotion::recognition;
    const rg::ClassMap classes = rg::class_map(mv.entries());
    const rg::RecognitionResult recog = rg::recognize(
        mv.entries(), mv.index(), classes, qr::features_2d(input), rg::RecognizerOptions{}, excluded);
    const auto summary = recog.summary(rg::Method::kLng);
    state.counters["recog_walk"] = summary.count("walk") ? summary.at("walk") : 0.0;
    state.counters["recog_fps"] = static_cast<double>(recog.frames.size()) / recog.seconds;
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
