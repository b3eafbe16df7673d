#include "render/scene.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/error.h"

namespace knit {
namespace {

using json = nlohmann::json;

const char* typeName(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    case json::value_t::string: return "a string";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "an integer";
    case json::value_t::number_float: return "a number";
    default: return "a value";
  }
}

/// Walks one JSON object: typed reads with defaults and ranges, and a final check that no
/// key was left unread (unknown keys are errors).
class Obj {
 public:
  Obj(const json& j, std::string ptr, const std::string& file) : j_(j), ptr_(std::move(ptr)), file_(file) {
    if (!j_.is_object()) fail(ptr_.empty() ? "/" : ptr_, std::string("expected an object, got ") + typeName(j_));
  }
  ~Obj() noexcept(false) {
    if (std::uncaught_exceptions()) return;
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!seen_.count(it.key())) {
        std::string allowed;
        for (const auto& k : seen_) allowed += (allowed.empty() ? "" : ", ") + k;
        fail(path(it.key()), "unknown key, expected one of: " + allowed);
      }
  }

  std::string path(const std::string& key) const { return ptr_ + "/" + key; }
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw InputError(file_, where, what);
  }
  bool has(const std::string& key) { seen_.insert(key); return j_.contains(key); }
  const json& raw(const std::string& key) { seen_.insert(key); return j_.at(key); }
  void allow(const std::string& key) { seen_.insert(key); }

  double num(const std::string& key, double def, double lo, double hi, bool loOpen = false, bool hiOpen = false) {
    if (!has(key)) return def;
    const json& v = j_.at(key);
    if (!v.is_number()) fail(path(key), std::string("expected a number, got ") + typeName(v));
    return checkRange(path(key), v.get<double>(), lo, hi, loOpen, hiOpen);
  }
  int integer(const std::string& key, int def, int lo, int hi) {
    if (!has(key)) return def;
    const json& v = j_.at(key);
    if (!v.is_number_integer()) fail(path(key), std::string("expected an integer, got ") + typeName(v));
    long long x = v.get<long long>();
    if (x < lo || x > hi) fail(path(key), "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(x));
    return int(x);
  }
  uint64_t u64(const std::string& key, uint64_t def) {
    if (!has(key)) return def;
    const json& v = j_.at(key);
    if (!v.is_number_integer() || v.get<long long>() < 0) fail(path(key), std::string("expected a non-negative integer, got ") + v.dump());
    return v.get<uint64_t>();
  }
  std::string str(const std::string& key, const std::string& def, const std::vector<std::string>& choices = {}) {
    if (!has(key)) return def;
    const json& v = j_.at(key);
    if (!v.is_string()) fail(path(key), std::string("expected a string, got ") + typeName(v));
    std::string s = v.get<std::string>();
    if (!choices.empty() && std::find(choices.begin(), choices.end(), s) == choices.end()) {
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
      fail(path(key), "expected one of " + list + ", got '" + s + "'");
    }
    return s;
  }
  Eigen::Vector3d vec3(const std::string& key, const Eigen::Vector3d& def) {
    if (!has(key)) return def;
    const json& v = j_.at(key);
    if (!v.is_array() || v.size() != 3) fail(path(key), "expected an array of 3 numbers");
    Eigen::Vector3d out;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number()) fail(path(key) + "/" + std::to_string(i), std::string("expected a number, got ") + typeName(v[i]));
      out[i] = v[i].get<double>();
    }
    return out;
  }
  Rgb rgb(const std::string& key, const Rgb& def, double hi) {
    if (!has(key)) return def;
    Eigen::Vector3d v = vec3(key, def.cast<double>().matrix());
    for (int i = 0; i < 3; ++i) checkRange(path(key) + "/" + std::to_string(i), v[i], 0, hi, false, false);
    return v.cast<float>().array();
  }
  bool boolean(const std::string& key, bool def) {
    if (!has(key)) return def;
    const json& v = j_.at(key);
    if (!v.is_boolean()) fail(path(key), std::string("expected true or false, got ") + typeName(v));
    return v.get<bool>();
  }

  double checkRange(const std::string& where, double x, double lo, double hi, bool loOpen, bool hiOpen) const {
    bool ok = (loOpen ? x > lo : x >= lo) && (hiOpen ? x < hi : x <= hi);
    if (!ok) {
      std::ostringstream os;
      os << "expected a number in " << (loOpen ? "(" : "[") << lo << ", " << hi << (hiOpen ? ")" : "]") << ", got " << x;
      fail(where, os.str());
    }
    return x;
  }

 private:
  const json& j_;
  std::string ptr_;
  const std::string& file_;
  std::set<std::string> seen_;
};

constexpr double kInf = 1e300;

YarnParams readYarn(Obj o) {
  YarnParams y;
  y.plyCount = o.integer("ply_count", y.plyCount, 1, 64);
  y.fibersPerPly = o.integer("fibers_per_ply", y.fibersPerPly, 1, 2000);
  y.fiberRadiusX = o.num("fiber_radius_x_mm", y.fiberRadiusX, 0, 1, true);
  y.fiberRadiusY = o.num("fiber_radius_y_mm", y.fiberRadiusY, 0, 1, true);
  y.fiberPitch = o.num("fiber_pitch_mm", y.fiberPitch, -1000, 1000);
  y.plyRadiusX = o.num("ply_radius_x_mm", y.plyRadiusX, 0, 50, true);
  y.plyRadiusY = o.num("ply_radius_y_mm", y.plyRadiusY, 0, 50, true);
  y.plyPitch = o.num("ply_pitch_mm", y.plyPitch, -1000, 1000);
  y.plyTwistRadius = o.num("ply_twist_radius_mm", y.plyTwistRadius, 0, 50);
  y.migration = o.num("migration", y.migration, 0, 1);
  y.jitterZ = o.num("jitter_z_mm", y.jitterZ, 0, 10);
  y.jitterXY = o.num("jitter_xy_mm", y.jitterXY, 0, 10);
  y.helixResolution = o.integer("helix_resolution", y.helixResolution, 4, 512);
  y.mapping = o.str("helix_mapping", "local", {"local", "global"}) == "global" ? HelixMapping::GlobalAxis
                                                                             : HelixMapping::LocalFrame;
  y.seed = o.u64("seed", y.seed);
  if (y.fiberPitch == 0 && y.plyPitch == 0)
    o.fail(o.path("ply_pitch_mm"), "expected a non-zero pitch for the fiber or the ply helix");
  return y;
}

Pattern readPattern(const json& v, const std::string& where, const std::filesystem::path& sceneFile,
                    std::string& name) {
  const std::string file = sceneFile.string();
  if (v.is_array()) {
    std::vector<std::string> rows;
    for (size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_string()) throw InputError(file, where + "/" + std::to_string(i), "expected a string of K and P");
      rows.push_back(v[i].get<std::string>());
    }
    name = "chart";
    try {
      return patternFromChart(rows);
    } catch (const std::invalid_argument& e) {
      throw InputError(file, where, std::string("bad chart: ") + e.what());
    }
  }
  if (!v.is_string()) throw InputError(file, where, "expected a pattern name, a chart (array of K/P rows) or a pattern file path");
  std::string s = v.get<std::string>();
  const auto& names = patternNames();
  if (std::find(names.begin(), names.end(), s) != names.end()) {
    name = s;
    return namedPattern(s);
  }
  std::filesystem::path p = s;
  if (p.is_relative()) p = sceneFile.parent_path() / p;
  if (s.find('/') == std::string::npos && s.find('.') == std::string::npos) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw InputError(file, where, "unknown pattern '" + s + "', expected one of " + list + ", a chart or a file path");
  }
  if (!std::filesystem::exists(p)) throw InputError(file, where, "pattern file '" + p.string() + "' does not exist");
  name = s;
  return loadPatternFile(p);
}

void readPatch(Obj o, Scene& sc) {
  PatchSpec& p = sc.patch;
  o.str("type", "knit_patch");
  if (o.has("pattern")) p.repeat = readPattern(o.raw("pattern"), o.path("pattern"), sc.file, p.patternName);
  else { p.repeat = namedPattern("stockinette"); p.patternName = "stockinette"; }
  if (o.has("stitches")) {
    const json& s = o.raw("stitches");
    if (!s.is_array() || s.size() != 2 || !s[0].is_number_integer() || !s[1].is_number_integer())
      o.fail(o.path("stitches"), "expected [columns, rows] as two integers");
    p.cols = s[0].get<int>();
    p.rows = s[1].get<int>();
    if (p.cols < 1 || p.cols > 400) o.fail(o.path("stitches") + "/0", "expected columns in [1, 400], got " + std::to_string(p.cols));
    if (p.rows < 1 || p.rows > 400) o.fail(o.path("stitches") + "/1", "expected rows in [1, 400], got " + std::to_string(p.rows));
  }
  p.stitchWidthMm = o.num("stitch_width_mm", p.stitchWidthMm, 0, 100, true);
  p.stitchHeightMm = o.num("stitch_height_mm", p.stitchHeightMm, 0, 100, true);
  if (o.has("yarn")) p.yarn = readYarn(Obj(o.raw("yarn"), o.path("yarn"), sc.file.string()));
  p.albedo = o.rgb("albedo", p.albedo, 1.0);
  p.roughness = o.num("roughness", p.roughness, 0.02, 1.0);
  p.densityScale = o.num("density_scale", p.densityScale, 0, 1000, true);
  if (o.has("voxel_size_mm")) {
    const json& v = o.raw("voxel_size_mm");
    if (v.is_string() && v.get<std::string>() == "auto") p.voxelSizeMm = 0;
    else if (v.is_number()) p.voxelSizeMm = o.checkRange(o.path("voxel_size_mm"), v.get<double>(), 0.005, 10, false, false);
    else o.fail(o.path("voxel_size_mm"), "expected \"auto\" or a number of millimeters");
  }
}

void readGround(Obj o, Scene& sc) {
  o.str("type", "ground");
  sc.ground.enabled = true;
  sc.ground.heightMm = o.num("height_mm", sc.ground.heightMm, -kInf, kInf);
  sc.ground.albedo = o.rgb("albedo", sc.ground.albedo, 1.0);
}

LightSpec readLight(Obj o) {
  LightSpec l;
  std::string type = o.str("type", "", {"sun", "environment", "sphere"});
  if (type.empty()) o.fail(o.path("type"), "expected a light type: sun, environment or sphere");
  if (type == "sun") {
    l.type = LightSpec::Type::Sun;
    l.direction = o.vec3("direction", l.direction);
    if (l.direction.norm() < 1e-9) o.fail(o.path("direction"), "expected a non-zero direction toward the sun");
    l.direction.normalize();
    l.color = o.rgb("irradiance", l.color, kInf);
  } else if (type == "environment") {
    l.type = LightSpec::Type::Environment;
    l.color = o.rgb("radiance", l.color, kInf);
  } else {
    l.type = LightSpec::Type::Sphere;
    l.position = o.vec3("position", l.position);
    l.radius = o.num("radius_mm", l.radius, 0, kInf, true);
    l.color = o.rgb("radiance", l.color, kInf);
  }
  return l;
}

uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) { h ^= c; h *= 1099511628211ull; }
  return h;
}

}  // namespace

Scene parseScene(const std::string& text, const std::filesystem::path& file) {
  Scene sc;
  sc.file = file;
  const std::string fname = file.string();
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(fname, "byte " + std::to_string(e.byte), "not valid JSON (" + std::string(e.what()).substr(std::string(e.what()).find(':') + 2) + ")");
  }
  sc.hash = fnv1a(root.dump());
  Obj top(root, "", fname);

  if (top.has("camera")) {
    Obj c(top.raw("camera"), "/camera", fname);
    sc.camera.position = c.vec3("position", sc.camera.position);
    sc.camera.target = c.vec3("target", sc.camera.target);
    sc.camera.up = c.vec3("up", sc.camera.up);
    sc.camera.fovDeg = c.num("fov_deg", sc.camera.fovDeg, 0, 180, true, true);
    if (c.has("resolution")) {
      const json& r = c.raw("resolution");
      if (!r.is_array() || r.size() != 2 || !r[0].is_number_integer() || !r[1].is_number_integer())
        c.fail("/camera/resolution", "expected [width, height] as two integers");
      sc.camera.width = r[0].get<int>();
      sc.camera.height = r[1].get<int>();
      if (sc.camera.width < 1 || sc.camera.width > 16384) c.fail("/camera/resolution/0", "expected a width in [1, 16384], got " + std::to_string(sc.camera.width));
      if (sc.camera.height < 1 || sc.camera.height > 16384) c.fail("/camera/resolution/1", "expected a height in [1, 16384], got " + std::to_string(sc.camera.height));
    }
    Eigen::Vector3d fwd = sc.camera.target - sc.camera.position;
    if (fwd.norm() < 1e-9) c.fail("/camera/target", "expected a target different from the position");
    if (fwd.normalized().cross(sc.camera.up).norm() < 1e-6) c.fail("/camera/up", "expected an up vector not parallel to the view direction");
  }

  if (top.has("film")) {
    Obj f(top.raw("film"), "/film", fname);
    sc.film.exposureEv = f.num("exposure_ev", sc.film.exposureEv, -20, 20);
  }

  if (top.has("integrator")) {
    Obj in(top.raw("integrator"), "/integrator", fname);
    sc.integrator.spp = in.integer("spp", sc.integrator.spp, 1, 1 << 20);
    sc.integrator.maxDepth = in.integer("max_depth", sc.integrator.maxDepth, 1, 100000);
    sc.integrator.rrDepth = in.integer("rr_depth", sc.integrator.rrDepth, 0, 100000);
    sc.integrator.seed = in.u64("seed", sc.integrator.seed);
  }

  if (top.has("lights")) {
    const json& ls = top.raw("lights");
    if (!ls.is_array()) top.fail("/lights", "expected an array of lights");
    for (size_t i = 0; i < ls.size(); ++i) sc.lights.push_back(readLight(Obj(ls[i], "/lights/" + std::to_string(i), fname)));
  }
  if (sc.lights.empty()) top.fail("/lights", "expected at least one light");

  if (!top.has("objects")) top.fail("/objects", "expected an array of objects with one knit_patch");
  const json& objs = top.raw("objects");
  if (!objs.is_array()) top.fail("/objects", "expected an array of objects");
  int patches = 0;
  for (size_t i = 0; i < objs.size(); ++i) {
    std::string ptr = "/objects/" + std::to_string(i);
    const json& o = objs[i];
    if (!o.is_object() || !o.contains("type") || !o["type"].is_string())
      throw InputError(fname, ptr + "/type", "expected an object with a type: knit_patch or ground");
    std::string type = o["type"].get<std::string>();
    if (type == "knit_patch") {
      if (++patches > 1) throw InputError(fname, ptr, "expected a single knit_patch per scene");
      readPatch(Obj(o, ptr, fname), sc);
    } else if (type == "ground") {
      readGround(Obj(o, ptr, fname), sc);
    } else {
      throw InputError(fname, ptr + "/type", "expected knit_patch or ground, got '" + type + "'");
    }
  }
  if (patches == 0) top.fail("/objects", "expected one object of type knit_patch");
  return sc;
}

Scene loadScene(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "", "cannot open the scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseScene(ss.str(), file);
}

Pattern loadPatternFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "", "cannot open the pattern file");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  size_t first = text.find_first_not_of(" \t\r\n");
  try {
    if (first != std::string::npos && text[first] == '{') {
      json j;
      try { j = json::parse(text); } catch (const json::parse_error& e) {
        throw InputError(file.string(), "byte " + std::to_string(e.byte), "not valid JSON");
      }
      Obj o(j, "", file.string());
      o.allow("name");
      if (!o.has("chart") || !o.raw("chart").is_array()) o.fail("/chart", "expected an array of K/P rows, bottom row first");
      std::vector<std::string> rows;
      for (const auto& r : o.raw("chart")) {
        if (!r.is_string()) o.fail("/chart", "expected strings of K and P");
        rows.push_back(r.get<std::string>());
      }
      return patternFromChart(rows);
    }
    // Chart text: one row a line, top row first as drawn; blank lines and '#' comments skipped.
    std::vector<std::string> rows;
    std::string line;
    std::istringstream ls(text);
    while (std::getline(ls, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty() || line[0] == '#') continue;
      rows.push_back(line);
    }
    std::reverse(rows.begin(), rows.end());
    return patternFromChart(rows);
  } catch (const std::invalid_argument& e) {
    throw InputError(file.string(), "", std::string("bad chart: ") + e.what());
  }
}

}  // namespace knit
