#include "farm/sweep.h"

#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"
#include "scene/scene.h"
#include "stitch/pattern.h"

namespace knit::farm {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {
// Splits at commas that are not inside brackets, braces or a quoted string.
std::vector<std::string> splitTopLevel(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;
  bool quoted = false;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quoted) {
      if (c == '\\' && i + 1 < s.size()) cur += s[i++];
      else if (c == '"') quoted = false;
    } else if (c == '"') {
      quoted = true;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if (c == ']' || c == '}') {
      --depth;
    } else if (c == ',' && depth == 0) {
      out.push_back(cur);
      cur.clear();
      continue;
    }
    cur += c;
  }
  out.push_back(cur);
  return out;
}

// A scene names yarn and pattern files relative to itself. The sweep's scenes live in
// FARMDIR/scenes/, so such references are made absolute against the base scene's folder.
void absolutizeFileReferences(json& scene, const fs::path& baseDir) {
  if (!scene.contains("objects") || !scene["objects"].is_array()) return;
  const auto& names = patternNames();
  for (auto& o : scene["objects"]) {
    if (!o.is_object()) continue;
    for (const char* key : {"yarn", "pattern"}) {
      if (!o.contains(key) || !o[key].is_string()) continue;
      const std::string s = o[key].get<std::string>();
      if (std::string(key) == "pattern" && std::find(names.begin(), names.end(), s) != names.end()) continue;
      if (s.find('/') == std::string::npos && s.find('.') == std::string::npos) continue;  // a name, not a path
      if (fs::path(s).is_relative()) o[key] = fs::weakly_canonical(baseDir / s).string();
    }
  }
}
}  // namespace

Vary parseVary(const std::string& arg) {
  const std::string opt = "--vary " + arg;
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) throw InputError(opt, "", "expected KEY=V1,V2,... with KEY a JSON pointer such as /objects/0/albedo");
  Vary v;
  v.pointer = arg.substr(0, eq);
  try {
    (void)json::json_pointer(v.pointer);
  } catch (const json::exception&) {
    throw InputError(opt, "", "expected KEY to be a JSON pointer such as /objects/0/albedo, got '" + v.pointer + "'");
  }
  if (v.pointer.empty() || v.pointer[0] != '/')
    throw InputError(opt, "", "expected KEY to be a JSON pointer such as /objects/0/albedo, got '" + v.pointer + "'");
  for (const std::string& text : splitTopLevel(arg.substr(eq + 1))) {
    if (text.empty()) throw InputError(opt, "", "expected a non-empty value between commas");
    json value;
    try {
      value = json::parse(text);
    } catch (const json::parse_error&) {
      const char c = text[0];
      if (c == '[' || c == '{' || c == '"') throw InputError(opt, "", "value '" + text + "' is not valid JSON");
      value = text;  // a bare word such as a pattern name
    }
    v.values.push_back(std::move(value));
  }
  return v;
}

std::string valueLabel(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

std::vector<Job> writeSweep(const SweepSpec& spec) {
  if (spec.vary.empty()) throw InputError("--vary", "", "expected at least one --vary KEY=V1,V2,...");
  // The base must be a valid scene on its own.
  (void)loadScene(spec.base);
  json base = parseJson(readTextFile(spec.base, "base scene"), spec.base.string());
  const fs::path baseDir = fs::absolute(spec.base).parent_path();

  size_t total = 1;
  for (const auto& v : spec.vary) {
    for (const auto& w : spec.vary)
      if (&w < &v && w.pointer == v.pointer) throw InputError("--vary " + v.pointer, "", "the key is varied twice");
    total *= v.values.size();
    if (total > 1000000) throw InputError("--vary", "", "more than 1000000 combinations; split the sweep");
    // The pointer must name a value of the base, or a new key of an object that exists.
    const json::json_pointer ptr(v.pointer);
    if (!base.contains(ptr)) {
      const json::json_pointer parent = ptr.parent_pointer();
      if (!base.contains(parent) || !base[parent].is_object())
        throw InputError(spec.base.string(), v.pointer, "--vary names a key whose parent is not an object of the base scene");
    }
  }

  const int width = std::max<int>(4, int(std::to_string(total - 1).size()));
  std::vector<Job> jobs;
  std::vector<std::string> texts;
  for (size_t n = 0; n < total; ++n) {
    // Combination n: the last --vary changes fastest.
    json scene = base;
    json params = json::object();
    std::string described;
    size_t rest = n;
    std::vector<size_t> pick(spec.vary.size());
    for (size_t k = spec.vary.size(); k-- > 0;) {
      pick[k] = rest % spec.vary[k].values.size();
      rest /= spec.vary[k].values.size();
    }
    for (size_t k = 0; k < spec.vary.size(); ++k) {
      const json& value = spec.vary[k].values[pick[k]];
      scene[json::json_pointer(spec.vary[k].pointer)] = value;
      params[spec.vary[k].pointer] = value;
      described += (described.empty() ? "" : " ") + spec.vary[k].pointer + "=" + valueLabel(value);
    }
    absolutizeFileReferences(scene, baseDir);
    const std::string text = scene.dump(2) + "\n";
    // Validate with the renderer's own reader: its message names the pointer and the value.
    Scene parsed = parseScene(text, spec.base.string() + " with --vary " + described);

    std::string id = std::to_string(n);
    id = std::string(width - id.size(), '0') + id;
    Job job;
    job.id = id;
    const std::string sceneRel = "scenes/" + id + ".json", exr = "renders/" + id + ".exr", png = "renders/" + id + ".png";
    job.command = {spec.knitrender.string(), sceneRel, "-o", exr, "--png", png};
    job.inputs = {sceneRel};
    job.outputs = {exr, png};
    job.hashedOutputs = {exr, png};
    job.sceneHash = hashHex(parsed.hash);
    job.params = params;
    job.threadsFlag = "--threads";
    job.samples = double(parsed.integrator.spp) * parsed.camera.width * parsed.camera.height;
    jobs.push_back(std::move(job));
    texts.push_back(text);
  }

  // Everything is written into a sibling temporary folder that becomes FARMDIR by one rename.
  const fs::path dir = fs::absolute(spec.farmDir).lexically_normal();
  const fs::path target = dir.filename().empty() ? dir.parent_path() : dir;
  if (fs::exists(target) && !(fs::is_directory(target) && fs::is_empty(target)))
    throw InputError(spec.farmDir.string(), "", "the farm directory exists and is not empty; choose a new one");
  if (!fs::is_directory(target.parent_path()))
    throw InputError(spec.farmDir.string(), "", "its parent directory '" + target.parent_path().string() + "' does not exist");
  const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp" + std::to_string(::getpid()));
  try {
    fs::remove_all(tmp);
    fs::create_directories(tmp / "scenes");
    fs::create_directories(tmp / "renders");
    for (size_t n = 0; n < jobs.size(); ++n) {
      std::ofstream os(tmp / jobs[n].inputs[0], std::ios::binary);
      os << texts[n];
      if (!os) throw std::runtime_error((tmp / jobs[n].inputs[0]).string() + ": write failed");
    }
    writeManifest(tmp, jobs);
    json vary = json::array();
    for (const auto& v : spec.vary) vary.push_back({{"pointer", v.pointer}, {"values", v.values}});
    json farm = {{"kind", "sweep"}, {"base", fs::absolute(spec.base).lexically_normal().string()},
                 {"vary", vary}, {"jobs", jobs.size()}, {"created", std::time(nullptr)}};
    writeFileAtomically(tmp / "farm.json", farm.dump(2) + "\n");
    if (fs::exists(target)) fs::remove(target);  // the empty folder it replaces
    fs::rename(tmp, target);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  return jobs;
}

}  // namespace knit::farm
