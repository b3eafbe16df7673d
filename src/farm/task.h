// knitfarm-task: runs one job of a farm, the unit both backends schedule (a local pool's
// process, a Slurm array task). It skips a job that is done, removes temporaries a killed
// attempt left, runs the command with its output in FARMDIR/logs/ID.log, retries a failure up
// to a limit, and records every attempt in FARMDIR/state/ID.json.
#pragma once

#include <filesystem>
#include <vector>

#include "farm/manifest.h"

namespace knit::farm {

struct TaskOptions {
  int retries = 2;   ///< further attempts after a failure (not after bad input, exit 2, or a cancel)
  int threads = 0;   ///< passed with the job's threads_flag when > 0
  bool quietWhenBusy = false;  ///< say nothing about a job another runner holds (workers that pull jobs)
};

/// Runs job `index` (its line in jobs.jsonl, from 0). Returns 0 when the job is done, the
/// command's exit code when it failed, 128 + signal when SIGINT/SIGTERM stopped it (the
/// command gets the signal too and removes its unfinished outputs).
int runTask(const std::filesystem::path& farmDir, size_t index, const TaskOptions& options);
/// The same with the job list read once by the caller.
int runTask(const std::filesystem::path& farmDir, const std::vector<Job>& jobs, size_t index, const TaskOptions& options);

/// A worker that pulls jobs: goes once through `indices`, starting at position
/// `start` and wrapping around, and runs every job that is neither done nor held by another
/// runner (its state/ID.lock), so W workers started on the same list share it out as they
/// finish. Returns the worst exit code of the jobs it ran (128 + signal when it was stopped).
int runWorker(const std::filesystem::path& farmDir, const std::vector<size_t>& indices, size_t start, const TaskOptions& options);

}  // namespace knit::farm
