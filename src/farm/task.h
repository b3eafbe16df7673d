// knitfarm-task: runs one job of a farm, the unit both backends schedule (a local pool's
// process, a Slurm array task). It skips a job that is done, removes temporaries a killed
// attempt left, runs the command with its output in FARMDIR/logs/ID.log, retries a failure up
// to a limit, and records every attempt in FARMDIR/state/ID.json.
#pragma once

#include <filesystem>

namespace knit::farm {

struct TaskOptions {
  int retries = 2;   ///< further attempts after a failure (not after bad input, exit 2, or a cancel)
  int threads = 0;   ///< passed with the job's threads_flag when > 0
};

/// Runs job `index` (its line in jobs.jsonl, from 0). Returns 0 when the job is done, the
/// command's exit code when it failed, 128 + signal when SIGINT/SIGTERM stopped it (the
/// command gets the signal too and removes its unfinished outputs).
int runTask(const std::filesystem::path& farmDir, size_t index, const TaskOptions& options);

}  // namespace knit::farm
