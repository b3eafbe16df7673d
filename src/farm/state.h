// What the farm knows about each job: its state file (FARMDIR/state/ID.json, written by the
// process that runs it), whether its outputs are done, and the summary knitfarm status shows.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "farm/manifest.h"

namespace knit::farm {

/// The record of a job's latest attempt, written atomically by `knitfarm-task`.
struct JobRecord {
  std::string status;        ///< "" (never started), "running", "done" or "failed"
  int attempts = 0;          ///< attempts started, over every submission
  std::string host;          ///< where the latest attempt ran
  long pid = 0;              ///< its runner's process id
  std::string slurmJob;      ///< "ARRAYID_TASK" under Slurm, "" otherwise
  double started = 0, ended = 0;  ///< Unix times (s)
  double seconds = 0;        ///< wall time of the latest attempt
  int exitCode = 0;          ///< of the command (128 + signal when it was killed)
  std::string lastLog;       ///< last non-empty line of the job's log
};

std::filesystem::path stateFile(const std::filesystem::path& farmDir, const Job& job);
std::filesystem::path logFile(const std::filesystem::path& farmDir, const Job& job);

/// The record of a job ({} with status "" when it has none or it is unreadable).
JobRecord readRecord(const std::filesystem::path& farmDir, const Job& job);
void writeRecord(const std::filesystem::path& farmDir, const Job& job, const JobRecord& r);

/// Done means every output exists and every hashed output carries the job's scene hash
/// (EXR/PNG attribute knit:scene_hash, JSON key "scene_hash"). On false, `why` says which
/// output is missing or stale.
bool outputsDone(const std::filesystem::path& farmDir, const Job& job, std::string* why = nullptr);

/// Removes the temporaries that an atomic writer (core/atomic_file.h: ".STEM.tmpPID.EXT")
/// killed before its rename left beside the job's outputs, whatever their age or host: the
/// caller holds the job's lock. Returns how many it removed.
int removeStaleTemporaries(const std::filesystem::path& farmDir, const Job& job);

/// The last non-empty line of a text file ("" if none), read from its end.
std::string lastLine(const std::filesystem::path& file);

enum class JobState { Pending, Running, Done, Failed };

/// A job's state as status shows it. A record that says "running" whose runner is gone (its
/// pid is dead on this host, or its Slurm task left the queue) is Failed, with `note` saying so.
struct JobView {
  JobState state = JobState::Pending;
  JobRecord record;
  std::string note;
};

/// `slurmActive` lists the "ARRAYID_TASK" ids that squeue still shows (null: Slurm was not
/// asked, then only local runners are checked).
std::vector<JobView> viewJobs(const std::filesystem::path& farmDir, const std::vector<Job>& jobs,
                              const std::vector<std::string>* slurmActive);

}  // namespace knit::farm
