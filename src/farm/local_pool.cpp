#include "farm/local_pool.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/atomic_file.h"
#include "core/progress.h"
#include "farm/process.h"
#include "farm/state.h"

namespace knit::farm {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {
fs::path poolFile(const fs::path& farmDir) { return farmDir / "local.json"; }

}  // namespace

std::vector<size_t> jobsNotDone(const fs::path& farmDir, const std::vector<Job>& jobs) {
  std::vector<size_t> out;
  for (size_t i = 0; i < jobs.size(); ++i)
    if (!outputsDone(farmDir, jobs[i])) out.push_back(i);
  return out;
}

size_t runLocal(const fs::path& farmDir, const std::vector<size_t>& indices, const LocalOptions& options, const PoolTick& tick) {
  const int slots = std::max(1, options.jobs);
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  const int threads = options.threads > 0 ? options.threads : std::max(1, cores / slots);
  const fs::path runner = selfDirectory() / "knitfarm-task";
  const fs::path dir = fs::absolute(farmDir);

  blockFarmSignals();
  writeFileAtomically(poolFile(dir), json({{"pid", long(::getpid())}, {"host", hostName()}}).dump() + "\n");
  std::map<pid_t, size_t> running;
  size_t next = 0, finished = 0, failed = 0;
  int stopSignal = 0;
  auto report = [&] {
    if (tick) tick(finished, running.size());
  };
  report();
  while (next < indices.size() || !running.empty()) {
    // Keep every slot busy until a stop was asked for.
    while (!stopSignal && next < indices.size() && int(running.size()) < slots) {
      std::vector<std::string> argv = {runner.string(), dir.string(), "--index", std::to_string(indices[next]),
                                       "--retries", std::to_string(options.retries), "--threads", std::to_string(threads)};
      running[spawn({argv, "", "", true})] = indices[next];
      ++next;
      report();
    }
    if (stopSignal && running.empty()) break;
    const Event ev = waitEvent(0.5);
    if (ev.signal) {
      stopSignal = ev.signal;
      for (const auto& [pid, i] : running) ::kill(pid, SIGTERM);
    } else if (ev.pid > 0 && running.erase(ev.pid)) {
      ++finished;
      if (ev.exitCode != 0) ++failed;
      report();
    }
  }
  std::error_code ec;
  fs::remove(poolFile(dir), ec);
  if (stopSignal) throw Cancelled{};
  return failed;
}

long runningPool(const fs::path& farmDir) {
  std::ifstream in(poolFile(farmDir));
  if (!in) return 0;
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception&) {
    return 0;
  }
  const long pid = j.value("pid", 0L);
  if (j.value("host", "") != hostName() || pid <= 0 || pid == long(::getpid())) return 0;
  std::ifstream comm("/proc/" + std::to_string(pid) + "/comm");
  std::string name;
  std::getline(comm, name);
  return name == "knitfarm" ? pid : 0;
}

bool cancelLocal(const fs::path& farmDir) {
  const long pid = runningPool(farmDir);
  return pid > 0 && ::kill(pid_t(pid), SIGTERM) == 0;
}

}  // namespace knit::farm
