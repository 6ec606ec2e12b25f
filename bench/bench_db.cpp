// Database throughput. The synthetic generator streams trials of the 14-marker set
// (168 bytes per frame) into one transaction; it needs >= 1 million frames per second
// including the commit. Counters: frames/s and bytes/s (Google Benchmark's rate counters).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "quadmotion/database.hpp"

namespace qm = quadmotion;

namespace {

qm::Motion make_trial(int64_t frames, int index) {
  std::vector<std::string> names;
  for (int m = 0; m < 14; ++m) names.push_back("M" + std::to_string(m));
  qm::Motion mo(frames, names, 120);
  for (size_t i = 0; i < mo.xyz.size(); ++i) mo.xyz[i] = static_cast<float>(i % 9973) * 0.5f;
  mo.meta.name = "trial" + std::to_string(index);
  mo.meta.subject = "S1";
  return mo;
}

std::filesystem::path bench_file() {
  return std::filesystem::temp_directory_path() /
         ("quadmotion-bench-db-" + std::to_string(::getpid()) + ".qmdb");
}

// range(0) = frames per trial, range(1) = trials per transaction.
void BM_AddTrialsOneTransaction(benchmark::State& state) {
  const int64_t frames = state.range(0);
  const int trials = static_cast<int>(state.range(1));
  std::vector<qm::Motion> motions;
  for (int t = 0; t < trials; ++t) motions.push_back(make_trial(frames, t));
  const auto file = bench_file();
  for (auto _ : state) {
    state.PauseTiming();
    qm::Database db = qm::Database::create(file, true);
    state.ResumeTiming();
    {
      qm::Database::Transaction tx(db);
      for (const auto& m : motions) db.add_trial(m, "horse14");
      tx.commit();
    }
  }
  std::filesystem::remove(file);
  const double total = static_cast<double>(frames) * trials * static_cast<double>(state.iterations());
  state.counters["frames_per_s"] = benchmark::Counter(total, benchmark::Counter::kIsRate);
  state.SetBytesProcessed(static_cast<int64_t>(total * 168));
}
BENCHMARK(BM_AddTrialsOneTransaction)
    ->Args({1000000, 1})
    ->Args({10000, 100})
    ->Args({1200, 1000})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_LoadAllTrials(benchmark::State& state) {
  const int64_t frames = state.range(0);
  const int trials = static_cast<int>(state.range(1));
  const auto file = bench_file();
  {
    qm::Database db = qm::Database::create(file, true);
    qm::Database::Transaction tx(db);
    for (int t = 0; t < trials; ++t) db.add_trial(make_trial(frames, t), "horse14");
    tx.commit();
  }
  qm::Database db = qm::Database::open(file, true);
  for (auto _ : state) {
    int64_t n = 0;
    for (const auto& t : db.trials()) n += db.load(t.id).num_frames;
    benchmark::DoNotOptimize(n);
  }
  std::filesystem::remove(file);
  const double total = static_cast<double>(frames) * trials * static_cast<double>(state.iterations());
  state.counters["frames_per_s"] = benchmark::Counter(total, benchmark::Counter::kIsRate);
  state.SetBytesProcessed(static_cast<int64_t>(total * 168));
}
BENCHMARK(BM_LoadAllTrials)
    ->Args({1000000, 1})
    ->Args({1200, 1000})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
