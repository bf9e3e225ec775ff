#pragma once
// A parallel loop over independent items with progress reports, for the long data stages
// (synthesis, training). Each item must write only what it owns.

#include <atomic>
#include <chrono>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace panoman {

/// Runs fn(i) for i in [0, n) on `threads` threads (the caller's among them). progress(stage,
/// done, n), if set, is called from a reporter thread every 200 ms and once at the end. The first
/// exception thrown by fn stops the loop and is rethrown.
inline void parallelFor(int n, int threads, const std::string& stage,
                        const std::function<void(const std::string&, int, int)>& progress,
                        const std::function<void(int)>& fn) {
  std::atomic<int> next{0}, done{0};
  std::exception_ptr failure;
  std::mutex failureMutex;
  auto work = [&] {
    for (int i; (i = next++) < n;) {
      try {
        fn(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failureMutex);
        if (!failure) failure = std::current_exception();
        next = n;
      }
      ++done;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(work);
  std::thread reporter;
  if (progress) {
    reporter = std::thread([&] {
      while (done < n && !failure) {
        progress(stage, done, n);
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
    });
  }
  work();
  for (auto& t : pool) t.join();
  if (reporter.joinable()) reporter.join();
  if (failure) std::rethrow_exception(failure);
  if (progress) progress(stage, n, n);
}

}  // namespace panoman
