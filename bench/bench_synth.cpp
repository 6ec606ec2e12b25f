// Throughput of the synthetic generator: generation alone (one 10 s trial at 120 Hz, per
// marker set, with and without noise and gaps) and generation streamed into a SQLite
// database. Counter `frames_per_second` is frames generated (and stored) per wall second;
// the goal is at least 1e6 for generation plus storage. BM_GenerateTrial's rate is per CPU
// second of the benchmark thread (Google Benchmark's default) unless UseRealTime is shown.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "quadmotion/database.hpp"
#include "quadmotion/synth.hpp"

namespace qs = quadmotion::synth;

static void BM_GenerateTrial(benchmark::State& state) {
  qs::SynthOptions o;
  o.markerset = state.range(0) ? "horse14" : "horse-vhdc";
  o.noise_mm = state.range(1) ? 1.0 : 0.0;
  o.gaps = state.range(1) ? 0.01 : 0.0;
  int64_t frames = 0;
  int take = 1;
  for (auto _ : state) {
    auto t = qs::generate_trial(o, take % 5, take % 2 ? qs::Gait::kWalk : qs::Gait::kTrot, 1 + take % 3);
    benchmark::DoNotOptimize(t.motion.xyz.data());
    frames += t.motion.num_frames;
    ++take;
  }
  state.counters["frames_per_second"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.SetLabel(o.markerset + (state.range(1) ? " noise 1 mm, gaps 1%" : ""));
}
BENCHMARK(BM_GenerateTrial)->Args({1, 0})->Args({1, 1})->Args({0, 0})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GenerateTrial)->Args({1, 0})->Unit(benchmark::kMicrosecond)->UseRealTime();

// Generation plus storage: the whole database streamed into SQLite in one transaction.
// Arguments: horses (x walk, trot x 3 trials) and seconds per trial. 5 x 10 s is the default
// database (36k frames); 5 x 100 s is 360k frames in 30 long trials; 500 x 10 s is a large
// database of 3.6 million frames in 3,000 ordinary trials (0.6 GB on disk), the
// case the throughput goal is about: the first ~64 MB are dominated by filling the fresh
// SQLite page cache (page faults), the steady state by copying into pages and the kernel.
static void BM_GenerateAndStore(benchmark::State& state) {
  qs::SynthOptions o;
  o.horses = static_cast<int>(state.range(0));
  o.trials = 3;
  o.seconds = static_cast<double>(state.range(1));
  const auto path = std::filesystem::temp_directory_path() /
                    ("quadmotion-bench-synth-" + std::to_string(::getpid()) + ".qmdb");
  int64_t frames = 0;
  double gen = 0, total = 0, cpu = 0;
  for (auto _ : state) {
    auto sum = qs::create_database(o, path, true, false);
    frames += sum.frames;
    gen += sum.generate_seconds;
    total += sum.seconds;
    cpu += sum.cpu_seconds;
  }
  std::filesystem::remove(path);
  state.counters["frames"] = static_cast<double>(o.total_frames());
  state.counters["frames_per_second"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["frames_per_cpu_second"] = cpu > 0 ? static_cast<double>(frames) / cpu : 0.0;
  state.counters["generation_share"] = total > 0 ? gen / total : 0.0;
}
// Rates per wall second (UseRealTime) and per process CPU second (MeasureProcessCPUTime,
// meaningful when other jobs share the machine).
BENCHMARK(BM_GenerateAndStore)
    ->Args({5, 10})
    ->Args({5, 100})
    ->Args({500, 10})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_GenerateAndStore)->Args({500, 10})->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

BENCHMARK_MAIN();
