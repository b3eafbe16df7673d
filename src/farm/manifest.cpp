#include "farm/manifest.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"

namespace knit::farm {
namespace fs = std::filesystem;
using json = nlohmann::json;

std::string hashHex(uint64_t hash) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", (unsigned long long)hash);
  return buf;
}

json toJson(const Job& job) {
  json j = {{"id", job.id},           {"command", job.command},   {"inputs", job.inputs},
            {"outputs", job.outputs}, {"hashed_outputs", job.hashedOutputs}, {"scene_hash", job.sceneHash},
            {"params", job.params}};
  if (!job.threadsFlag.empty()) j["threads_flag"] = job.threadsFlag;
  if (job.samples > 0) j["samples"] = job.samples;
  return j;
}

Job jobFromJson(const json& j, const std::string& file, const std::string& where) {
  auto fail = [&](const std::string& key, const std::string& what) { throw InputError(file, where + ": /" + key, what); };
  if (!j.is_object()) throw InputError(file, where, "expected a job object");
  for (const auto& [k, v] : j.items())
    if (k != "id" && k != "command" && k != "inputs" && k != "outputs" && k != "hashed_outputs" && k != "scene_hash" &&
        k != "params" && k != "threads_flag" && k != "samples")
      fail(k, "unknown key");
  auto strings = [&](const char* key, bool required) {
    std::vector<std::string> out;
    if (!j.contains(key)) {
      if (required) fail(key, "expected an array of strings");
      return out;
    }
    const json& a = j[key];
    if (!a.is_array()) fail(key, "expected an array of strings");
    for (size_t i = 0; i < a.size(); ++i) {
      if (!a[i].is_string() || a[i].get<std::string>().empty())
        fail(std::string(key) + "/" + std::to_string(i), "expected a non-empty string");
      out.push_back(a[i].get<std::string>());
    }
    return out;
  };
  Job job;
  if (!j.contains("id") || !j["id"].is_string() || j["id"].get<std::string>().empty()) fail("id", "expected a non-empty string");
  job.id = j["id"].get<std::string>();
  if (job.id.find_first_of("/\\ \t\n") != std::string::npos || job.id[0] == '.')
    fail("id", "expected an id usable as a file name (no '/', blanks or leading '.'), got '" + job.id + "'");
  job.command = strings("command", true);
  if (job.command.empty()) fail("command", "expected at least the program to run");
  job.inputs = strings("inputs", false);
  job.outputs = strings("outputs", true);
  if (job.outputs.empty()) fail("outputs", "expected at least one output (a job is done when its outputs exist)");
  job.hashedOutputs = strings("hashed_outputs", false);
  for (const auto& h : job.hashedOutputs)
    if (std::find(job.outputs.begin(), job.outputs.end(), h) == job.outputs.end())
      fail("hashed_outputs", "'" + h + "' is not among the outputs");
  for (const auto& p : job.outputs)
    if (fs::path(p).is_absolute() || p.find("..") != std::string::npos)
      fail("outputs", "expected paths inside the farm directory, got '" + p + "'");
  if (j.contains("scene_hash")) {
    if (!j["scene_hash"].is_string()) fail("scene_hash", "expected 16 hex digits");
    job.sceneHash = j["scene_hash"].get<std::string>();
  }
  if (!job.hashedOutputs.empty() && job.sceneHash.size() != 16) fail("scene_hash", "expected 16 hex digits");
  if (j.contains("params")) {
    if (!j["params"].is_object()) fail("params", "expected an object of varied values");
    job.params = j["params"];
  }
  if (j.contains("threads_flag")) {
    if (!j["threads_flag"].is_string()) fail("threads_flag", "expected an option such as --threads");
    job.threadsFlag = j["threads_flag"].get<std::string>();
  }
  if (j.contains("samples")) {
    if (!j["samples"].is_number() || j["samples"].get<double>() < 0) fail("samples", "expected a non-negative number");
    job.samples = j["samples"].get<double>();
  }
  return job;
}

std::vector<Job> readManifest(const fs::path& farmDir) {
  const fs::path file = farmDir / kManifestName;
  if (!fs::exists(file)) throw InputError(file.string(), "", "no job list here (is this a farm directory written by knitfarm sweep?)");
  // A job list of a million jobs is about 400 MB.
  std::istringstream in(readTextFile(file, "job list", uint64_t(1) << 30));
  std::vector<Job> jobs;
  std::set<std::string> ids;
  int lineNo = 0;
  for (std::string line; std::getline(in, line);) {
    ++lineNo;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = "line " + std::to_string(lineNo);
    json j;
    try {
      j = parseJson(line, file.string());
    } catch (const InputError& e) {
      // The line's own "line 1, column C" becomes the file's "line N, column C".
      const std::string& w = e.where();
      throw InputError(file.string(), w.rfind("line 1, ", 0) == 0 ? where + w.substr(6) : where + ": " + w, e.expected());
    }
    Job job = jobFromJson(j, file.string(), where);
    if (!ids.insert(job.id).second) throw InputError(file.string(), where + ": /id", "duplicate job id '" + job.id + "'");
    jobs.push_back(std::move(job));
  }
  if (jobs.empty()) throw InputError(file.string(), "", "expected at least one job");
  return jobs;
}

void writeManifest(const fs::path& farmDir, const std::vector<Job>& jobs) {
  std::ostringstream os;
  for (const auto& j : jobs) os << toJson(j).dump() << '\n';
  writeFileAtomically(farmDir / kManifestName, os.str());
}

}  // namespace knit::farm
