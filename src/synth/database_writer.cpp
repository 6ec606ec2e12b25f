// Streaming a synthetic database into SQLite: one trial at a time inside one transaction,
// so memory stays at one trial whatever the database size, and an interrupted run leaves
// nothing behind.
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <deque>
#include <exception>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <system_error>
#include <thread>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::synth {
namespace {

std::string options_json(const SynthOptions& o) {
  nlohmann::json j;
  j["horses"] = o.horses;
  std::vector<std::string> gaits;
  for (Gait g : o.gaits) gaits.push_back(gait_name(g));
  j["gaits"] = gaits;
  j["trials"] = o.trials;
  j["seconds"] = o.seconds;
  j["fps"] = o.fps;
  j["seed"] = o.seed;
  j["markerset"] = o.markerset;
  j["noise_mm"] = o.noise_mm;
  j["gaps"] = o.gaps;
  j["overground"] = o.overground;
  j["curve_radius_m"] = o.curve_radius_m;
  j["session"] = o.session;
  return j.dump();
}

}  // namespace

std::string SynthSummary::to_json() const {
  nlohmann::json j;
  j["trials"] = trials;
  j["frames"] = frames;
  j["seconds"] = seconds;
  j["generate_seconds"] = generate_seconds;
  j["frames_per_second"] = frames_per_second;
  j["cpu_seconds"] = cpu_seconds;
  j["frames_per_cpu_second"] = frames_per_cpu_second;
  return j.dump();
}

// Over 80 lines: the two-stage pipeline (worker thread, bounded queue, recycled buffers) and
// its timing are one piece; see the comment inside.
SynthSummary write_database(const SynthOptions& options, Database& db, Progress* progress) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const std::clock_t c0 = std::clock();
  SynthSummary sum;
  Database::Transaction tx(db);
  db.set_meta("synth.seed", std::to_string(options.seed));
  db.set_meta("synth.options", options_json(options));

  // Two-stage pipeline: a worker thread generates the trials in order into a queue of at
  // most kQueue trials while this thread stores them (the Database is only touched here).
  // Memory stays at a few trials whatever the database size; output is identical to a
  // sequential run because every trial has its own random stream. Stored trials go back to
  // the worker (`spare`) so their buffers are reused instead of freed and faulted in again.
  constexpr size_t kQueue = 2;
  std::mutex mu;
  std::condition_variable cv;
  std::deque<SynthTrial> queue;
  std::vector<SynthTrial> spare;  // stored trials handed back for their buffers
  bool produced_all = false, stop = false;
  std::exception_ptr worker_error;
  double gen = 0;
  std::thread worker([&] {
    try {
      for (int horse = 0; horse < options.horses; ++horse)
        for (Gait gait : options.gaits)
          for (int take = 1; take <= options.trials; ++take) {
            SynthTrial trial;
            {
              std::lock_guard lock(mu);
              if (!spare.empty()) {
                trial = std::move(spare.back());
                spare.pop_back();
              }
            }
            const auto g0 = Clock::now();
            generate_trial(options, horse, gait, take, trial);
            const double dt = std::chrono::duration<double>(Clock::now() - g0).count();
            std::unique_lock lock(mu);
            gen += dt;
            cv.wait(lock, [&] { return queue.size() < kQueue || stop; });
            if (stop) return;
            queue.push_back(std::move(trial));
            cv.notify_all();
          }
    } catch (...) {
      std::lock_guard lock(mu);
      worker_error = std::current_exception();
    }
    std::lock_guard lock(mu);
    produced_all = true;
    cv.notify_all();
  });
  auto stop_worker = [&] {
    {
      std::lock_guard lock(mu);
      stop = true;
    }
    cv.notify_all();
    if (worker.joinable()) worker.join();
  };
  try {
    for (;;) {
      SynthTrial trial;
      {
        std::unique_lock lock(mu);
        cv.wait(lock, [&] { return !queue.empty() || produced_all; });
        if (queue.empty()) break;
        trial = std::move(queue.front());
        queue.pop_front();
        cv.notify_all();
      }
      const int64_t id = db.add_trial(trial.motion, options.markerset);
      for (auto& a : trial.annotations) a.trial = id;
      db.add_annotations(trial.annotations);
      sum.trials += 1;
      sum.frames += trial.motion.num_frames;
      {
        std::lock_guard lock(mu);
        if (spare.size() < kQueue) spare.push_back(std::move(trial));
      }
      if (progress) progress->update(sum.frames);
    }
  } catch (...) {
    stop_worker();
    throw;
  }
  stop_worker();
  if (worker_error) std::rethrow_exception(worker_error);
  tx.commit();
  sum.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  sum.generate_seconds = gen;
  sum.frames_per_second = sum.seconds > 0 ? static_cast<double>(sum.frames) / sum.seconds : 0.0;
  sum.cpu_seconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  sum.frames_per_cpu_second = sum.cpu_seconds > 0 ? static_cast<double>(sum.frames) / sum.cpu_seconds : 0.0;
  return sum;
}

SynthSummary create_database(const SynthOptions& options, const std::filesystem::path& path, bool overwrite,
                             bool show_progress) {
  namespace fs = std::filesystem;
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  std::error_code ec;
  if (fs::exists(path, ec) && !overwrite)
    throw DatabaseError(path.string() + ": exists; pass --force to overwrite it");
  if (fs::is_directory(path, ec)) throw DatabaseError(path.string() + ": is a directory");
  // Build beside the target, then rename: the old file survives any failure.
  fs::path tmp = path;
  tmp += ".partial";
  auto cleanup = [&] {
    for (const char* suffix : {"", "-journal", "-wal", "-shm"}) {
      fs::path p = tmp;
      p += suffix;
      fs::remove(p, ec);
    }
  };
  cleanup();
  SynthSummary sum;
  try {
    Database db = Database::create(tmp, true);
    std::optional<Progress> bar;
    if (show_progress) bar.emplace("synth", options.total_frames());
    sum = write_database(options, db, bar ? &*bar : nullptr);
    if (bar) bar->finish();
  } catch (...) {
    cleanup();
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    cleanup();
    throw DatabaseError(path.string() + ": cannot move the new database into place: " + ec.message());
  }
  return sum;
}

}  // namespace quadmotion::synth
