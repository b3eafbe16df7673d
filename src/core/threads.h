// Starting worker threads where the system may refuse some: under a memory limit on thread
// stacks or a process limit, a large --threads must not end in std::terminate.
#pragma once

#include <functional>
#include <system_error>
#include <thread>
#include <vector>

namespace knit {

/// Starts threads running task(0), task(1), ... task(n - 1) and returns them; the first thread
/// the system refuses to start ends the starting, so the result may hold fewer than n (none,
/// even). The caller runs the tasks of the missing threads itself, or has the started ones
/// share their work.
inline std::vector<std::thread> startThreads(int n, const std::function<void(int)>& task) {
  std::vector<std::thread> pool;
  pool.reserve(size_t(n > 0 ? n : 0));
  for (int t = 0; t < n; ++t) {
    try {
      pool.emplace_back(task, t);
    } catch (const std::system_error&) {
      break;
    }
  }
  return pool;
}

}  // namespace knit
