#include "farm/state.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "farm/image_meta.h"
#include "farm/process.h"

namespace knit::farm {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {
// A live runner process, knitfarm-task (guards against a reused pid).
bool runnerAlive(long pid) {
  if (pid <= 0 || ::kill(pid_t(pid), 0) != 0) return false;
  std::ifstream comm("/proc/" + std::to_string(pid) + "/comm");
  std::string name;
  std::getline(comm, name);
  return name == "knitfarm-task";
}
}  // namespace

fs::path stateFile(const fs::path& farmDir, const Job& job) { return farmDir / "state" / (job.id + ".json"); }
fs::path logFile(const fs::path& farmDir, const Job& job) { return farmDir / "logs" / (job.id + ".log"); }

JobRecord readRecord(const fs::path& farmDir, const Job& job) {
  JobRecord r;
  std::ifstream in(stateFile(farmDir, job));
  if (!in) return r;
  try {
    json j = json::parse(in);
    r.status = j.value("status", "");
    r.attempts = j.value("attempts", 0);
    r.host = j.value("host", "");
    r.pid = j.value("pid", 0L);
    r.slurmJob = j.value("slurm_job", "");
    r.started = j.value("started", 0.0);
    r.ended = j.value("ended", 0.0);
    r.seconds = j.value("seconds", 0.0);
    r.exitCode = j.value("exit_code", 0);
    r.lastLog = j.value("last_log", "");
  } catch (const json::exception&) {
    return JobRecord{};
  }
  return r;
}

void writeRecord(const fs::path& farmDir, const Job& job, const JobRecord& r) {
  json j = {{"id", job.id},          {"status", r.status},   {"attempts", r.attempts},   {"host", r.host},
            {"pid", r.pid},          {"slurm_job", r.slurmJob}, {"started", r.started}, {"ended", r.ended},
            {"seconds", r.seconds},  {"exit_code", r.exitCode}, {"last_log", r.lastLog}};
  fs::create_directories(farmDir / "state");
  writeFileAtomically(stateFile(farmDir, job), j.dump() + "\n");
}

bool outputsDone(const fs::path& farmDir, const Job& job, std::string* why) {
  auto no = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  for (const auto& out : job.outputs)
    if (!fs::is_regular_file(farmDir / out)) return no(out + " is missing");
  for (const auto& out : job.hashedOutputs) {
    const fs::path file = farmDir / out;
    std::string hash;
    if (file.extension() == ".json") {
      std::ifstream in(file);
      try {
        const json j = json::parse(in);
        if (j.is_object() && j.contains("scene_hash") && j["scene_hash"].is_string()) hash = j["scene_hash"].get<std::string>();
      } catch (const json::exception&) {
        return no(out + " is not valid JSON");
      }
    } else {
      hash = imageStringAttribute(file, "knit:scene_hash");
    }
    if (hash != job.sceneHash)
      return no(out + (hash.empty() ? " carries no scene hash" : " was made from another scene (hash " + hash + ")"));
  }
  return true;
}

int removeStaleTemporaries(const fs::path& farmDir, const Job& job) {
  int removed = 0;
  for (const auto& out : job.outputs) removed += AtomicFile::removeStaleTemporaries(farmDir / out, false, true);
  return removed;
}

std::string lastLine(const fs::path& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) return "";
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 4096);
  in.seekg(from);
  std::string tail((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Progress bars end lines with '\r': treat it as a line end too.
  std::replace(tail.begin(), tail.end(), '\r', '\n');
  std::istringstream ss(tail);
  std::string last;
  for (std::string line; std::getline(ss, line);)
    if (line.find_first_not_of(" \t") != std::string::npos) last = line;
  return last;
}

std::vector<JobView> viewJobs(const fs::path& farmDir, const std::vector<Job>& jobs, const std::vector<std::string>* slurmActive) {
  const std::string host = hostName();
  std::vector<JobView> views;
  views.reserve(jobs.size());
  for (const auto& job : jobs) {
    JobView v;
    v.record = readRecord(farmDir, job);
    const std::string& s = v.record.status;
    if (s == "done") {
      std::string why;
      v.state = outputsDone(farmDir, job, &why) ? JobState::Done : JobState::Failed;
      if (v.state == JobState::Failed) v.note = "recorded done, but " + why;
    } else if (s == "running") {
      bool gone = false;
      if (!v.record.slurmJob.empty())
        gone = slurmActive && std::find(slurmActive->begin(), slurmActive->end(), v.record.slurmJob) == slurmActive->end();
      else
        gone = v.record.host == host && !runnerAlive(v.record.pid);
      v.state = gone ? JobState::Failed : JobState::Running;
      if (gone) v.note = "lost: its runner " + (v.record.slurmJob.empty() ? "pid " + std::to_string(v.record.pid) : "Slurm task " + v.record.slurmJob) + " ended without a record (killed?)";
    } else if (s == "failed") {
      v.state = JobState::Failed;
    }
    views.push_back(std::move(v));
  }
  return views;
}

}  // namespace knit::farm
