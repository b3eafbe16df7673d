// The Slurm backend: the jobs of a farm as one `sbatch --array` (per chunk of the site's
// MaxArraySize), each array task a `knitfarm-task` for one manifest line (or a group of them),
// with per-task logs.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace knit::farm {

struct SlurmOptions {
  std::string partition;   ///< "" for the cluster's default
  std::string time;        ///< --time, e.g. 00:10:00 ("" for the partition's default)
  std::string mem;         ///< --mem, e.g. 4G ("" for the default)
  int throttle = 0;        ///< at most this many tasks at once (%K), 0 for no limit
  int cpusPerTask = 1;     ///< --cpus-per-task, also each command's thread count
  bool requeue = false;    ///< --requeue: Slurm may requeue a task after a node failure or preemption
  int retries = 2;         ///< passed to each task
  int group = 1;           ///< jobs per array task, run one after the other (for short jobs)
  int workers = 0;         ///< > 0: this many array tasks that each take the next free job until none is left
};

/// Checks that sbatch, squeue and a controller answer, and that the partition exists; throws
/// knit::InputError with one line ("--backend slurm: ...") before anything is submitted.
void checkSlurm(const SlurmOptions& options);

/// "0-3,5,7-9" for sorted indices (an --array list).
std::string arrayRanges(const std::vector<size_t>& sorted);

/// Submits the jobs with these manifest indices, `group` to an array task, or as `workers`
/// array tasks that share them out (knitfarm-task --worker); returns the array job ids. Writes FARMDIR/slurm/task.sh and the submission's task file (a line of manifest
/// indices per array task), and appends each array to FARMDIR/slurm/submissions.jsonl.
std::vector<std::string> submitSlurm(const std::filesystem::path& farmDir, const std::vector<size_t>& indices,
                                     const SlurmOptions& options);

/// The array job ids this farm has submitted.
std::vector<std::string> submittedArrays(const std::filesystem::path& farmDir);

/// The "ARRAYID_TASK" ids of these arrays that squeue still shows (pending or running);
/// nullopt when squeue cannot be asked.
std::optional<std::vector<std::string>> activeSlurmTasks(const std::filesystem::path& farmDir,
                                                         const std::vector<std::string>& arrays);

/// scancel of every array of this farm still queued; returns how many were signalled.
int cancelSlurm(const std::filesystem::path& farmDir);

}  // namespace knit::farm
