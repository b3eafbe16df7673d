#include "farm/slurm.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "farm/process.h"

namespace knit::farm {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {
std::string firstLine(const std::string& s) {
  const auto nl = s.find('\n');
  std::string l = s.substr(0, nl);
  while (!l.empty() && (l.back() == '\r' || l.back() == ' ')) l.pop_back();
  return l;
}

// The site's MaxArraySize (array task ids must stay below it); Slurm's default is 1001.
size_t maxArraySize() {
  const Captured c = capture({"scontrol", "show", "config"});
  std::istringstream ss(c.out);
  for (std::string line; std::getline(ss, line);) {
    if (line.rfind("MaxArraySize", 0) != 0) continue;
    const auto eq = line.find('=');
    if (eq != std::string::npos) {
      try {
        return std::max<size_t>(1, std::stoul(line.substr(eq + 1)));
      } catch (const std::exception&) {
      }
    }
  }
  return 1001;
}

// The job name of a farm's arrays: knitfarm-<its folder's name> (squeue filters on it).
std::string jobName(const fs::path& farmDir) {
  fs::path p = fs::absolute(farmDir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return "knitfarm-" + p.filename().string();
}

// A word safe inside double quotes of a bash script.
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\' || c == '$' || c == '`') q += '\\';
    q += c;
  }
  return q + "\"";
}
}  // namespace

void checkSlurm(const SlurmOptions& options) {
  const std::string where = "--backend slurm";
  for (const char* tool : {"sbatch", "squeue", "scancel", "sinfo"})
    if (resolveProgram(tool).empty())
      throw InputError(where, "", std::string(tool) + " is not on PATH: install Slurm (scripts/slurm-cluster.sh start runs a single-node cluster) or use --backend local");
  const Captured c = capture({"sinfo", "-h", "-o", "%R"});
  if (c.exitCode != 0) throw InputError(where, "", "no Slurm controller answers (sinfo: " + firstLine(c.err) + ")");
  if (!options.partition.empty()) {
    std::istringstream ss(c.out);
    std::string list;
    bool found = false;
    for (std::string p; std::getline(ss, p);) {
      found |= p == options.partition;
      list += (list.empty() ? "" : ", ") + p;
    }
    if (!found) throw InputError(where, "--partition " + options.partition, "no such partition (the cluster has: " + list + ")");
  }
}

std::string arrayRanges(const std::vector<size_t>& sorted) {
  std::string out;
  for (size_t i = 0; i < sorted.size();) {
    size_t j = i;
    while (j + 1 < sorted.size() && sorted[j + 1] == sorted[j] + 1) ++j;
    out += (out.empty() ? "" : ",") + std::to_string(sorted[i]) + (j > i ? "-" + std::to_string(sorted[j]) : "");
    i = j + 1;
  }
  return out;
}

std::vector<std::string> submitSlurm(const fs::path& farmDir, const std::vector<size_t>& indices, const SlurmOptions& options) {
  if (indices.empty()) return {};
  fs::path dir = fs::absolute(farmDir).lexically_normal();
  if (dir.filename().empty()) dir = dir.parent_path();
  fs::create_directories(dir / "slurm");
  fs::create_directories(dir / "logs");

  // The tasks of this submission: line t of its task file lists the manifest lines that
  // array task t (+ the chunk's offset) runs, `group` of them, one after the other.
  // With workers, the file has one line, the whole list, which every worker walks from its own
  // start, taking what no other has taken.
  const size_t group = options.workers > 0 ? indices.size() : size_t(std::max(1, options.group));
  std::ostringstream lines;
  size_t taskCount = 0;
  for (size_t i = 0; i < indices.size(); i += group, ++taskCount)
    lines << arrayRanges(std::vector<size_t>(indices.begin() + std::ptrdiff_t(i),
                                             indices.begin() + std::ptrdiff_t(std::min(indices.size(), i + group))))
          << '\n';
  const size_t workers = options.workers > 0 ? std::min(indices.size(), size_t(options.workers)) : 0;
  if (workers) taskCount = workers;
  const std::string stamp = std::to_string(std::time(nullptr)) + "-" + std::to_string(::getpid());
  const fs::path taskFile = dir / "slurm" / ("tasks-" + stamp + ".txt");
  writeFileAtomically(taskFile, lines.str());

  // The batch script: the task's line of the task file, run by knitfarm-task.
  const fs::path script = dir / "slurm" / "task.sh";
  std::ostringstream sh;
  sh << "#!/bin/bash\n"
     << "# A Slurm array task runs the jobs of jobs.jsonl on line (task id + offset) of its task file;\n"
     << "# with workers, every task walks line 1 and takes the jobs no other has taken\n"
     << "# (written by knitfarm run --backend slurm).\n"
     << "set -euo pipefail\n"
     << "task=$((SLURM_ARRAY_TASK_ID + KNITFARM_OFFSET))\n"
     << "runner=(" << quoted((selfDirectory() / "knitfarm-task").string()) << ' ' << quoted(dir.string()) << " --retries "
     << options.retries << " --threads \"${SLURM_CPUS_PER_TASK:-" << options.cpusPerTask << "}\")\n"
     << "if [[ ${KNITFARM_WORKERS:-0} -gt 0 ]]; then\n"
     << "  exec \"${runner[@]}\" --index \"$(sed -n 1p \"$KNITFARM_TASKS\")\" --worker \"$task\" --workers \"$KNITFARM_WORKERS\"\n"
     << "fi\n"
     << "exec \"${runner[@]}\" --index \"$(sed -n \"$((task + 1))p\" \"$KNITFARM_TASKS\")\"\n";
  writeFileAtomically(script, sh.str());
  ::chmod(script.c_str(), 0755);

  // Task ids must stay below MaxArraySize: larger submissions are split with an offset each.
  const size_t chunk = maxArraySize();
  std::vector<std::string> ids;
  std::string submissions;
  for (size_t offset = 0; offset < taskCount; offset += chunk) {
    const size_t n = std::min(chunk, taskCount - offset);
    std::string array = n == 1 ? "0" : "0-" + std::to_string(n - 1);
    if (options.throttle > 0) array += "%" + std::to_string(options.throttle);
    std::vector<std::string> argv = {"sbatch", "--parsable", "--array=" + array, "--job-name=" + jobName(dir),
                                     "--output=" + (dir / "logs" / "slurm-%A_%a.out").string(), "--chdir=" + dir.string(),
                                     "--cpus-per-task=" + std::to_string(options.cpusPerTask),
                                     "--export=ALL,KNITFARM_OFFSET=" + std::to_string(offset) + ",KNITFARM_TASKS=" + taskFile.string() +
                                         ",KNITFARM_WORKERS=" + std::to_string(workers)};
    if (!options.partition.empty()) argv.push_back("--partition=" + options.partition);
    if (!options.time.empty()) argv.push_back("--time=" + options.time);
    if (!options.mem.empty()) argv.push_back("--mem=" + options.mem);
    argv.push_back(options.requeue ? "--requeue" : "--no-requeue");
    argv.push_back(script.string());
    const Captured c = capture(argv);
    const std::string id = firstLine(c.out).substr(0, firstLine(c.out).find(';'));
    if (c.exitCode != 0 || id.empty() || !std::all_of(id.begin(), id.end(), ::isdigit))
      throw std::runtime_error("sbatch refused the array " + array + ": " + firstLine(c.err.empty() ? c.out : c.err));
    ids.push_back(id);
    const std::vector<size_t> jobs =
        workers ? indices
                : std::vector<size_t>(indices.begin() + std::ptrdiff_t(offset * group),
                                      indices.begin() + std::ptrdiff_t(std::min(indices.size(), (offset + n) * group)));
    submissions += json({{"array", id}, {"offset", offset}, {"tasks", n}, {"jobs", arrayRanges(jobs)},
                         {"task_file", taskFile.filename().string()}, {"submitted", std::time(nullptr)}}).dump() + "\n";
  }
  std::ofstream log(dir / "slurm" / "submissions.jsonl", std::ios::app);
  log << submissions;
  return ids;
}

std::vector<std::string> submittedArrays(const fs::path& farmDir) {
  std::vector<std::string> ids;
  std::ifstream in(farmDir / "slurm" / "submissions.jsonl");
  for (std::string line; std::getline(in, line);) {
    try {
      const json j = json::parse(line);
      ids.push_back(j.at("array").get<std::string>());
    } catch (const json::exception&) {
    }
  }
  return ids;
}

std::optional<std::vector<std::string>> activeSlurmTasks(const fs::path& farmDir, const std::vector<std::string>& arrays) {
  if (arrays.empty()) return std::vector<std::string>{};
  if (resolveProgram("squeue").empty()) return std::nullopt;
  // -r lists every array task on a line of its own, pending ones included; the name keeps the
  // answer to this farm's arrays on a busy cluster.
  const Captured c = capture({"squeue", "-h", "-r", "-o", "%i", "--name=" + jobName(farmDir)});
  if (c.exitCode != 0) return std::nullopt;
  std::vector<std::string> active;
  std::istringstream ss(c.out);
  for (std::string id; std::getline(ss, id);) {
    const auto us = id.find('_');
    if (us != std::string::npos && std::find(arrays.begin(), arrays.end(), id.substr(0, us)) != arrays.end())
      active.push_back(id);
  }
  return active;
}

int cancelSlurm(const fs::path& farmDir) {
  const auto arrays = submittedArrays(farmDir);
  const auto active = activeSlurmTasks(farmDir, arrays);
  if (!active) throw InputError("--backend slurm", "", "squeue does not answer; cannot tell which tasks to cancel");
  std::vector<std::string> queued;
  for (const auto& a : arrays)
    for (const auto& t : *active)
      if (t.rfind(a + "_", 0) == 0) {
        queued.push_back(a);
        break;
      }
  if (queued.empty()) return 0;
  std::vector<std::string> argv = {"scancel"};
  argv.insert(argv.end(), queued.begin(), queued.end());
  const Captured c = capture(argv);
  if (c.exitCode != 0) throw std::runtime_error("scancel: " + firstLine(c.err));
  return int(queued.size());
}

}  // namespace knit::farm
