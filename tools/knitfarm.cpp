// knitfarm: batch renders on a local process pool or a Slurm cluster, resumable, nothing lost.
//   knitfarm sweep BASE.json --vary KEY=V1,V2,... [--vary ...] -o FARMDIR
//   knitfarm run FARMDIR [--backend local|slurm] [-j N] [--partition P --time T --mem M --throttle K] [--no-wait]
//   knitfarm status FARMDIR | resume FARMDIR | cancel FARMDIR | collect FARMDIR
// Each job runs in a knitfarm-task process (tools/knitfarm_task.cpp).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_main.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "farm/collect.h"
#include "farm/local_pool.h"
#include "farm/manifest.h"
#include "farm/process.h"
#include "farm/slurm.h"
#include "farm/state.h"
#include "farm/sweep.h"
#include "progress_bar.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace knit;
using namespace knit::farm;

namespace {
/// The options of run and resume; resume starts from those of the last run (FARMDIR/backend.json).
struct Backend {
  std::string name = "local";
  LocalOptions local;
  SlurmOptions slurm;
  bool wait = true;
};

json toJson(const Backend& b) {
  return {{"backend", b.name},          {"jobs", b.local.jobs},        {"threads", b.local.threads},
          {"retries", b.local.retries}, {"partition", b.slurm.partition}, {"time", b.slurm.time},
          {"mem", b.slurm.mem},         {"throttle", b.slurm.throttle}, {"cpus_per_task", b.slurm.cpusPerTask},
          {"requeue", b.slurm.requeue}, {"group", b.slurm.group}, {"workers", b.slurm.workers}};
}

Backend lastBackend(const fs::path& farmDir) {
  Backend b;
  std::ifstream in(farmDir / "backend.json");
  if (!in) return b;
  try {
    const json j = json::parse(in);
    b.name = j.value("backend", b.name);
    b.local.jobs = j.value("jobs", b.local.jobs);
    b.local.threads = j.value("threads", b.local.threads);
    b.local.retries = b.slurm.retries = j.value("retries", b.local.retries);
    b.slurm.partition = j.value("partition", "");
    b.slurm.time = j.value("time", "");
    b.slurm.mem = j.value("mem", "");
    b.slurm.throttle = j.value("throttle", 0);
    b.slurm.cpusPerTask = j.value("cpus_per_task", 1);
    b.slurm.requeue = j.value("requeue", false);
    b.slurm.group = j.value("group", 1);
    b.slurm.workers = j.value("workers", 0);
  } catch (const json::exception&) {
  }
  return b;
}


double unixNow() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

std::vector<JobView> currentViews(const fs::path& farmDir, const std::vector<Job>& jobs) {
  const auto arrays = submittedArrays(farmDir);
  const auto active = activeSlurmTasks(farmDir, arrays);
  return viewJobs(farmDir, jobs, active ? &*active : nullptr);
}

// ---------------------------------------------------------------------------------------
int status(const fs::path& farmDir) {
  const auto jobs = readManifest(farmDir);
  const auto views = currentViews(farmDir, jobs);
  size_t count[4] = {0, 0, 0, 0};
  double doneSeconds = 0, first = 0, last = 0;
  for (const auto& v : views) {
    ++count[int(v.state)];
    if (v.state == JobState::Done) doneSeconds += v.record.seconds;
    if (v.record.started > 0) first = first == 0 ? v.record.started : std::min(first, v.record.started);
    last = std::max({last, v.record.ended, v.record.started});
  }
  const size_t done = count[int(JobState::Done)], running = count[int(JobState::Running)],
               failed = count[int(JobState::Failed)], pending = count[int(JobState::Pending)];
  std::printf("%s: %zu jobs: %zu done, %zu running, %zu failed, %zu pending\n", farmDir.string().c_str(), jobs.size(), done,
              running, failed, pending);
  const int width = 30;
  const double fraction = double(done) / double(jobs.size());
  const int filled = int(fraction * width);
  std::string eta = "?";
  if (done > 0 && done < jobs.size()) {
    // Mean time of the finished jobs, the remaining ones run as many at once as run now.
    const double mean = doneSeconds / double(done);
    eta = formatDuration(mean * double(jobs.size() - done) / double(std::max<size_t>(1, running)));
  } else if (done == jobs.size()) {
    eta = "0:00";
  }
  const double elapsed = first > 0 ? (running ? unixNow() : last) - first : 0;
  std::printf("[%s%s] %3d%%  elapsed %s  eta %s", std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(),
              int(fraction * 100), formatDuration(elapsed).c_str(), eta.c_str());
  if (done) std::printf("  (%.1f s a job over %zu done)", doneSeconds / double(done), done);
  std::printf("\n");
  for (size_t i = 0; i < jobs.size(); ++i) {
    const auto& v = views[i];
    if (v.state == JobState::Running)
      std::printf("running %s on %s%s (attempt %d, %s)\n", jobs[i].id.c_str(), v.record.host.c_str(),
                  v.record.slurmJob.empty() ? "" : (" as Slurm " + v.record.slurmJob).c_str(), v.record.attempts,
                  formatDuration(unixNow() - v.record.started).c_str());
    if (v.state == JobState::Failed)
      std::printf("failed  %s (attempts %d, exit %d): %s\n", jobs[i].id.c_str(), v.record.attempts, v.record.exitCode,
                  (v.note.empty() ? v.record.lastLog : v.note).c_str());
  }
  return 0;
}

// ---------------------------------------------------------------------------------------
int run(const fs::path& farmDir, const Backend& b, bool quiet) {
  const auto jobs = readManifest(farmDir);
  if (b.name != "local" && b.name != "slurm") throw InputError("--backend", b.name, "expected local or slurm");
  if (b.name == "slurm") checkSlurm(b.slurm);
  if (b.slurm.workers > 0 && b.slurm.group > 1) throw InputError("--workers", std::to_string(b.slurm.workers), "expected either --workers or --group, not both");
  if (const long pool = runningPool(farmDir))
    throw InputError(farmDir.string(), "", "a local pool (pid " + std::to_string(pool) + ") runs this farm; wait for it or knitfarm cancel it");

  // What is to run: not done, and not running or queued now (a rerun never duplicates).
  const auto views = currentViews(farmDir, jobs);
  std::vector<size_t> toRun;
  size_t busy = 0;
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (views[i].state == JobState::Running) ++busy;
    else if (views[i].state != JobState::Done) toRun.push_back(i);
  }
  const auto arrays = submittedArrays(farmDir);
  if (const auto active = activeSlurmTasks(farmDir, arrays); active && !active->empty() && !toRun.empty())
    throw InputError(farmDir.string(), "", std::to_string(active->size()) +
                                               " Slurm tasks of this farm are still queued; wait for them or knitfarm cancel first");
  writeFileAtomically(farmDir / "backend.json", toJson(b).dump(2) + "\n");
  if (toRun.empty()) {
    if (!quiet) std::fprintf(stderr, "knitfarm: nothing to run: %zu of %zu jobs done%s\n", jobs.size() - busy, jobs.size(),
                             busy ? (", " + std::to_string(busy) + " running").c_str() : "");
    return 0;
  }

  ProgressBar bar(quiet);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string stage = std::to_string(toRun.size()) + " jobs";
  if (b.name == "local") {
    const size_t failed = runLocal(farmDir, toRun, b.local, [&](size_t finished, size_t) {
      bar.update(stage, double(finished) / double(toRun.size()));
    });
    bar.finish();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!quiet) std::fprintf(stderr, "knitfarm: %zu jobs in %.1f s on the local pool (%d at once), %zu failed\n", toRun.size(), s,
                             b.local.jobs, failed);
    if (failed) std::fprintf(stderr, "knitfarm: %zu jobs failed: knitfarm status %s names them\n", failed, farmDir.string().c_str());
    return failed ? 1 : 0;
  }

  const double submitted = unixNow();
  const auto ids = submitSlurm(farmDir, toRun, b.slurm);
  const double submitS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string idList;
  for (const auto& id : ids) idList += (idList.empty() ? "" : ",") + id;
  if (!quiet) std::fprintf(stderr, "knitfarm: submitted %zu jobs as Slurm array %s in %.2f s\n", toRun.size(), idList.c_str(), submitS);
  if (!b.wait) return 0;

  // Wait until no task of these arrays is queued, drawing the progress of the submitted jobs;
  // Ctrl-C stops the waiting, not the tasks.
  ProgressBar::installInterruptHandler();
  for (int silent = 0;;) {
    const auto active = activeSlurmTasks(farmDir, ids);
    silent = active ? 0 : silent + 1;  // polls 0.5 s apart
    if (silent > 120) throw std::runtime_error("squeue has not answered for 60 s; the tasks may still run (knitfarm status)");
    size_t finished = 0;
    for (size_t i : toRun) {
      // Only attempts of this submission count (a record may be a failure from before).
      const auto r = readRecord(farmDir, jobs[i]);
      finished += (r.status == "done" || r.status == "failed") && r.started >= submitted - 1;
    }
    if (!bar.update(stage, double(finished) / double(toRun.size()))) {
      bar.finish();
      std::fprintf(stderr, "knitfarm: stopped waiting; the Slurm tasks go on (knitfarm status / cancel %s)\n", farmDir.string().c_str());
      return 130;
    }
    if (active && active->empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  bar.finish();
  // Jobs whose runner was killed have no final record: count them from the outputs.
  const auto after = jobsNotDone(farmDir, jobs);
  size_t notDone = 0;
  for (size_t i : toRun) notDone += std::find(after.begin(), after.end(), i) != after.end();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!quiet) std::fprintf(stderr, "knitfarm: %zu jobs in %.1f s through Slurm, %zu not done\n", toRun.size(), s, notDone);
  if (notDone) std::fprintf(stderr, "knitfarm: %zu jobs not done: knitfarm status %s names them, knitfarm resume reruns them\n", notDone, farmDir.string().c_str());
  return notDone ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"knitfarm: batch renders on a local pool or a Slurm cluster, resumable"};
  app.require_subcommand(1);
  bool quiet = false;

  auto* sw = app.add_subcommand("sweep", "write one scene per combination of varied values and the job list");
  std::string base, swOut;
  std::vector<std::string> varies;
  sw->add_option("base", base, "base scene (JSON)")->required();
  sw->add_option("--vary", varies, "KEY=V1,V2,...: a JSON pointer into the scene and its values (repeatable)")->required();
  sw->add_option("-o,--output", swOut, "farm directory to create")->required();

  std::string farmDir;
  Backend opt;
  auto addBackend = [&](CLI::App* sub) {
    sub->add_option("farm", farmDir, "farm directory")->required();
    sub->add_option("--backend", opt.name, "local (a process pool here) or slurm (sbatch --array)");
    sub->add_option("-j,--jobs", opt.local.jobs, "local: jobs at once")->check(CLI::Range(1, 1024));
    sub->add_option("--threads", opt.local.threads, "local: threads per job (default: cores / jobs)")->check(CLI::Range(1, 1024));
    sub->add_option("--retries", opt.local.retries, "further attempts of a failed job")->check(CLI::Range(0, 100));
    sub->add_option("--partition", opt.slurm.partition, "slurm: partition");
    sub->add_option("--time", opt.slurm.time, "slurm: time limit per task (e.g. 00:30:00)");
    sub->add_option("--mem", opt.slurm.mem, "slurm: memory per task (e.g. 8G)");
    sub->add_option("--throttle", opt.slurm.throttle, "slurm: tasks at once (%K), 0 for no limit")->check(CLI::Range(0, 1000000));
    sub->add_option("--cpus-per-task", opt.slurm.cpusPerTask, "slurm: CPUs (and render threads) per task")->check(CLI::Range(1, 1024));
    sub->add_option("--group", opt.slurm.group, "slurm: jobs per array task, run one after the other (for jobs of a few seconds)")
        ->check(CLI::Range(1, 100000));
    sub->add_option("--workers", opt.slurm.workers, "slurm: this many array tasks, each taking the next free job until none is left "
                                                     "(instead of one task per job or --group)")->check(CLI::Range(0, 100000));
    sub->add_flag("--requeue", opt.slurm.requeue, "slurm: let Slurm requeue tasks after a node failure or preemption");
    sub->add_flag("!--no-wait", opt.wait, "slurm: submit and return instead of waiting for the tasks");
  };
  auto* rn = app.add_subcommand("run", "run every job that is not done");
  addBackend(rn);
  auto* rs = app.add_subcommand("resume", "run again what is not done, with the options of the last run unless given");
  addBackend(rs);

  auto* st = app.add_subcommand("status", "done / running / failed / pending, with a progress bar and ETA");
  st->add_option("farm", farmDir, "farm directory")->required();
  auto* cn = app.add_subcommand("cancel", "stop this farm's Slurm tasks and its local pool");
  cn->add_option("farm", farmDir, "farm directory")->required();
  auto* co = app.add_subcommand("collect", "write index.csv, index.json and contact_sheet.png");
  co->add_option("farm", farmDir, "farm directory")->required();
  int tileWidth = 256;
  co->add_option("--tile-width", tileWidth, "width of a render on the contact sheet (px)")->check(CLI::Range(16, 4096));

  for (auto* sub : {sw, rn, rs, co}) sub->add_flag("-q,--quiet", quiet, "no progress output");
  if (auto code = parseCommandLine(app, argc, argv)) return *code;

  return runReportingErrors("knitfarm", [&]() -> int {
    if (*sw) {
      SweepSpec spec;
      spec.base = base;
      spec.farmDir = swOut;
      spec.knitrender = "knitrender";
      for (const auto& v : varies) spec.vary.push_back(parseVary(v));
      const auto jobs = writeSweep(spec);
      if (!quiet) std::fprintf(stderr, "knitfarm: %zu scenes and %s in %s\n", jobs.size(), kManifestName, swOut.c_str());
      return 0;
    }
    if (*st) return status(farmDir);
    if (*co) {
      const auto r = collectFarm(farmDir, tileWidth);
      for (const auto& w : r.warnings) std::fprintf(stderr, "knitfarm: warning: %s\n", w.c_str());
      if (!quiet) std::fprintf(stderr, "knitfarm: %zu jobs (%zu done) in index.csv, index.json and contact_sheet.png (%zu renders)\n",
                               r.jobs, r.done, r.tiles);
      return 0;
    }
    if (*cn) {
      (void)readManifest(farmDir);
      const bool local = cancelLocal(farmDir);
      int arrays = 0;
      if (!submittedArrays(farmDir).empty()) arrays = cancelSlurm(farmDir);
      std::fprintf(stderr, "knitfarm: cancelled %d Slurm array(s)%s\n", arrays, local ? " and the local pool" : "");
      return 0;
    }
    // run / resume: resume starts from the options of the last run, given ones override.
    CLI::App* sub = *rn ? rn : rs;
    Backend b = *rs ? lastBackend(farmDir) : Backend{};
    auto given = [&](const char* name) { return sub->count(name) > 0; };
    if (given("--backend") || *rn) b.name = opt.name;
    if (given("--jobs") || *rn) b.local.jobs = opt.local.jobs;
    if (given("--threads") || *rn) b.local.threads = opt.local.threads;
    if (given("--retries") || *rn) b.local.retries = opt.local.retries;
    b.slurm.retries = b.local.retries;
    if (given("--partition") || *rn) b.slurm.partition = opt.slurm.partition;
    if (given("--time") || *rn) b.slurm.time = opt.slurm.time;
    if (given("--mem") || *rn) b.slurm.mem = opt.slurm.mem;
    if (given("--throttle") || *rn) b.slurm.throttle = opt.slurm.throttle;
    if (given("--cpus-per-task") || *rn) b.slurm.cpusPerTask = opt.slurm.cpusPerTask;
    if (given("--requeue") || *rn) b.slurm.requeue = opt.slurm.requeue;
    if (given("--group") || *rn) b.slurm.group = opt.slurm.group;
    if (given("--workers") || *rn) b.slurm.workers = opt.slurm.workers;
    b.wait = opt.wait;
    return run(farmDir, b, quiet);
  });
}
