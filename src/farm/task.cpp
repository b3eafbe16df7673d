#include "farm/task.h"

#include <signal.h>
#include <sys/file.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>

#include "core/error.h"
#include "farm/manifest.h"
#include "farm/process.h"
#include "farm/state.h"

namespace knit::farm {
namespace fs = std::filesystem;

namespace {
double unixNow() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

std::string envOr(const char* name, const std::string& def) {
  const char* v = std::getenv(name);
  return v ? v : def;
}

void appendLine(const fs::path& file, const std::string& line) {
  std::ofstream os(file, std::ios::app);
  os << line << '\n';
}
}  // namespace

int runTask(const fs::path& farmDir, size_t index, const TaskOptions& options) {
  return runTask(farmDir, readManifest(farmDir), index, options);
}

int runWorker(const fs::path& farmDir, const std::vector<size_t>& indices, size_t start, const TaskOptions& options) {
  const std::vector<Job> jobs = readManifest(farmDir);
  TaskOptions o = options;
  o.quietWhenBusy = true;
  int worst = 0;
  for (size_t k = 0; k < indices.size(); ++k) {
    const int rc = runTask(farmDir, jobs, indices[(start + k) % indices.size()], o);
    if (rc > 128) return rc;  // stopped: the rest waits for a resume
    worst = std::max(worst, rc);
  }
  return worst;
}

int runTask(const fs::path& farmDir, const std::vector<Job>& jobs, size_t index, const TaskOptions& options) {
  if (index >= jobs.size())
    throw InputError((farmDir / kManifestName).string(), "--index",
                     "expected a job index below " + std::to_string(jobs.size()) + ", got " + std::to_string(index));
  const Job& job = jobs[index];
  fs::create_directories(farmDir / "state");
  fs::create_directories(farmDir / "logs");

  // One runner per job at a time: a second one (a duplicate submission) leaves it alone.
  const fs::path lockPath = farmDir / "state" / (job.id + ".lock");
  struct Lock {
    int fd;
    ~Lock() {
      if (fd >= 0) ::close(fd);
    }
  } lock{::open(lockPath.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)};
  if (lock.fd < 0 || ::flock(lock.fd, LOCK_EX | LOCK_NB) != 0) {
    if (!options.quietWhenBusy) std::fprintf(stderr, "knitfarm: job %s is being run by another runner; leaving it\n", job.id.c_str());
    return 0;
  }

  JobRecord rec = readRecord(farmDir, job);
  if (outputsDone(farmDir, job)) {
    // Done before (or by an earlier runner that was killed after its last rename).
    if (rec.status != "done") {
      rec.status = "done";
      writeRecord(farmDir, job, rec);
    }
    return 0;
  }
  // A missing input fails at once: no attempt could succeed.
  for (const auto& in : job.inputs)
    if (!fs::exists(farmDir / in)) {
      rec.status = "failed";
      rec.exitCode = 2;
      rec.lastLog = "input " + in + " is missing";
      writeRecord(farmDir, job, rec);
      appendLine(logFile(farmDir, job), "knitfarm: " + rec.lastLog);
      return 2;
    }

  std::vector<std::string> argv = job.command;
  if (options.threads > 0 && !job.threadsFlag.empty()) {
    argv.push_back(job.threadsFlag);
    argv.push_back(std::to_string(options.threads));
  }
  const std::string slurmJob = std::getenv("SLURM_ARRAY_JOB_ID")
                                   ? envOr("SLURM_ARRAY_JOB_ID", "") + "_" + envOr("SLURM_ARRAY_TASK_ID", "")
                                   : "";
  const fs::path log = logFile(farmDir, job);
  blockFarmSignals();

  int exitCode = 1;
  for (int attempt = 0; attempt <= options.retries; ++attempt) {
    const int stale = removeStaleTemporaries(farmDir, job);
    rec.status = "running";
    rec.attempts += 1;
    rec.host = hostName();
    rec.pid = long(::getpid());
    rec.slurmJob = slurmJob;
    rec.started = unixNow();
    rec.ended = 0;
    rec.exitCode = 0;
    rec.lastLog.clear();
    writeRecord(farmDir, job, rec);
    {
      std::string cmd;
      for (const auto& a : argv) cmd += (cmd.empty() ? "" : " ") + a;
      char head[160];
      const std::time_t t = std::time(nullptr);
      std::strftime(head, sizeof head, "%Y-%m-%dT%H:%M:%S", std::localtime(&t));
      appendLine(log, "== knitfarm: attempt " + std::to_string(rec.attempts) + " of job " + job.id + " on " + rec.host +
                          (slurmJob.empty() ? "" : " (Slurm " + slurmJob + ")") + " at " + head +
                          (stale ? ", removed " + std::to_string(stale) + " stale temporaries" : "") + ": " + cmd);
    }

    // Run the command; a SIGINT/SIGTERM to the runner is passed on and ends the attempts.
    const auto t0 = std::chrono::steady_clock::now();
    pid_t child = 0;
    int stopSignal = 0;
    try {
      child = spawn({argv, farmDir, log, true});
    } catch (const std::exception& e) {
      appendLine(log, std::string("knitfarm: ") + e.what());
      exitCode = 127;
    }
    while (child > 0) {
      const Event ev = waitEvent(1.0);
      if (ev.signal) {
        stopSignal = ev.signal;
        ::kill(child, ev.signal);
      } else if (ev.pid == child) {
        exitCode = ev.exitCode;
        child = 0;
      }
    }
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rec.ended = unixNow();
    rec.exitCode = exitCode;

    std::string why;
    if (exitCode == 0 && outputsDone(farmDir, job, &why)) {
      rec.status = "done";
      writeRecord(farmDir, job, rec);
      return 0;
    }
    if (exitCode == 0) {
      exitCode = 1;
      rec.exitCode = 1;
      appendLine(log, "knitfarm: the command ended with 0 but " + why);
    }
    rec.status = "failed";
    rec.lastLog = lastLine(log);
    if (stopSignal) {
      rec.lastLog = std::string("cancelled (") + (stopSignal == SIGINT ? "SIGINT" : "SIGTERM") + ")";
      appendLine(log, "knitfarm: " + rec.lastLog);
      writeRecord(farmDir, job, rec);
      return 128 + stopSignal;
    }
    writeRecord(farmDir, job, rec);
    if (exitCode == 2) break;  // bad input: another attempt cannot help
  }
  return exitCode;
}

}  // namespace knit::farm
