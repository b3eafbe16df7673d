// The embedded backend: a pool of at most N `knitfarm-task` processes on this machine.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <vector>

#include "farm/manifest.h"

namespace knit::farm {

struct LocalOptions {
  int jobs = 1;          ///< tasks at once
  int threads = 0;       ///< threads per task (0: the machine's cores / jobs, at least 1)
  int retries = 2;       ///< passed to each task
};

/// Called after each change: tasks finished so far (done or failed) and tasks running.
using PoolTick = std::function<void(size_t finished, size_t running)>;

/// The jobs (indices into the manifest) whose outputs are not done.
std::vector<size_t> jobsNotDone(const std::filesystem::path& farmDir, const std::vector<Job>& jobs);

/// Runs the given jobs, at most options.jobs at a time, and returns how many failed. The pool
/// records itself in FARMDIR/local.json (for knitfarm cancel) while it runs. A SIGINT or SIGTERM
/// is passed to every running task, which stops its command; then knit::Cancelled is thrown.
size_t runLocal(const std::filesystem::path& farmDir, const std::vector<size_t>& indices, const LocalOptions& options,
                const PoolTick& tick);

/// The pid of the pool running this farm on this machine, 0 if none runs.
long runningPool(const std::filesystem::path& farmDir);

/// Sends SIGTERM to the pool running this farm on this machine; false if none runs.
bool cancelLocal(const std::filesystem::path& farmDir);

}  // namespace knit::farm
