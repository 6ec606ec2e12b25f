// A small work-sharing loop for the evaluations and index builds: items [0, n) are handed
// out one at a time to a few threads (an atomic cursor, so uneven items balance out), each
// thread keeps its own scratch state, and the first exception any thread throws stops the
// others from taking more items and is rethrown on the calling thread after all have
// joined. Results must go to per-item slots (or be combined under the caller's own lock) so
// that they do not depend on the thread count.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace quadmotion {

// Threads for `items` items: `requested` (<= 0: one per core), at least 1, at most items.
inline int worker_count(int requested, size_t items) {
  const int n =
      requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, static_cast<int>(std::min<size_t>(static_cast<size_t>(n), std::max<size_t>(items, 1))));
}

// Calls make_body() once per thread, then that thread's body(i) for the items it takes.
// With one thread everything runs on the caller's thread.
template <class MakeBody>
void parallel_for(size_t items, int threads, MakeBody make_body) {
  std::atomic<size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto worker = [&] {
    try {
      auto body = make_body();
      for (size_t i = next++; i < items; i = next++) body(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      next = items;
    }
  };
  const int n = worker_count(threads, items);
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace quadmotion
