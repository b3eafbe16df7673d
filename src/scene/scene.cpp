#include "scene/scene.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/hash.h"
#include "core/json_object.h"
#include "core/param_table.h"
#include "core/text_file.h"
#include "scene/scene_keys.h"
#include "stitch/pattern_io.h"
#include "yarn/yarn_io.h"

namespace knit {
namespace {

using json = nlohmann::json;
using Obj = JsonObject;
namespace keys = scene_keys;

Pattern readPattern(const json& v, const std::string& where, const std::filesystem::path& sceneFile,
                    std::string& name, std::vector<std::filesystem::path>& filesRead) {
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
  filesRead.push_back(p);
  return loadPattern(p);
}

/// Keys shared by both fiber objects: yarn (inline or a file), appearance, voxel size.
void readFiberCommon(Obj& o, Scene& sc) {
  FiberObject& p = sc.object;
  if (o.has("yarn")) {
    const json& y = o.raw("yarn");
    if (y.is_string()) {
      std::filesystem::path f = y.get<std::string>();
      if (f.is_relative()) f = sc.file.parent_path() / f;
      if (!std::filesystem::exists(f)) o.fail(o.path("yarn"), "yarn file '" + f.string() + "' does not exist");
      sc.files.push_back(f);
      p.yarn = loadYarnFile(f, &sc.warnings);
    } else {
      Obj yo(y, o.path("yarn"), sc.file.string());
      p.yarn = readYarnParams(yo, &sc.warnings);
    }
  }
  readParams(o, p, keys::fiberCommon());
  if (o.has("voxel_size_mm")) {
    const json& v = o.raw("voxel_size_mm");
    if (v.is_string() && v.get<std::string>() == "auto") p.voxelSizeMm = 0;
    else if (v.is_number()) p.voxelSizeMm = o.checkRange(o.path("voxel_size_mm"), v.get<double>(), 0.005, 10, false, false);
    else o.fail(o.path("voxel_size_mm"), "expected \"auto\" or a number of millimeters");
  }
}

void readStraightYarn(Obj o, Scene& sc) {
  o.str("type", "straight_yarn");
  sc.object.pointer = o.path("").substr(0, o.path("").size() - 1);
  sc.object.kind = FiberObject::Kind::StraightYarn;
  sc.object.patternName = "straight yarn";
  readParams(o, sc.object, keys::straightYarn());
  readFiberCommon(o, sc);
}

/// The "stitches" key, [columns, rows], each an integer in [1, most] (kept where absent).
void readStitches(Obj& o, int most, int& cols, int& rows) {
  if (!o.has("stitches")) return;
  const json& st = o.raw("stitches");
  if (!st.is_array() || st.size() != 2 || !st[0].is_number_integer() || !st[1].is_number_integer())
    o.fail(o.path("stitches"), "expected [columns, rows] as two integers");
  cols = int(jsonInteger(st[0], o.file(), o.path("stitches") + "/0", 1, most, "columns"));
  rows = int(jsonInteger(st[1], o.file(), o.path("stitches") + "/1", 1, most, "rows"));
}

/// The "model" key of a BTF: a folder with the files training/latent/neuralbtf.py exports.
std::filesystem::path readBtfModel(Obj& o, Scene& sc) {
  if (!o.has("model")) o.fail(o.path("model"), "expected the neural BTF's model folder (training/latent: model_k*/)");
  std::filesystem::path m = o.str("model", "");
  if (m.is_relative()) m = sc.file.parent_path() / m;
  for (const char* f : {"btf.json", "decoder.onnx", "latents.npy"}) {
    if (!std::filesystem::is_regular_file(m / f))
      o.fail(o.path("model"), "expected a neural BTF folder with " + std::string(f) + ", '" + (m / f).string() + "' does not exist");
    sc.files.push_back(m / f);
  }
  return m;
}

void readBtfSurface(Obj o, Scene& sc) {
  o.str("type", "btf_surface");
  BtfSurfaceSpec b;
  b.pointer = o.path("").substr(0, o.path("").size() - 1);
  b.model = readBtfModel(o, sc);
  if (o.has("position_mm")) {
    const json& v = o.raw("position_mm");
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number() || !std::isfinite(v[0].get<double>()) ||
        !std::isfinite(v[1].get<double>()))
      o.fail(o.path("position_mm"), "expected [x, y], the lower left corner in mm");
    b.originMm = Eigen::Vector2d(v[0].get<double>(), v[1].get<double>());
  }
  readStitches(o, 100000, b.cols, b.rows);
  sc.surfaces.push_back(b);
}

void readPatch(Obj o, Scene& sc) {
  FiberObject& p = sc.object;
  o.str("type", "knit_patch");
  p.pointer = o.path("").substr(0, o.path("").size() - 1);
  p.kind = FiberObject::Kind::KnitPatch;
  if (o.has("pattern")) p.repeat = readPattern(o.raw("pattern"), o.path("pattern"), sc.file, p.patternName, sc.files);
  else { p.repeat = namedPattern("stockinette"); p.patternName = "stockinette"; }
  readStitches(o, 400, p.cols, p.rows);
  readParams(o, p, keys::knitPatch());
  if (o.has("irregularity")) {
    Obj io(o.raw("irregularity"), o.path("irregularity"), sc.file.string());
    readParams(io, p.irregularity, keys::irregularity());
  }
  if (o.has("relax") && o.raw("relax").is_object()) {
    Obj ro(o.raw("relax"), o.path("relax"), sc.file.string());
    p.relax = true;
    readParams(ro, p, keys::relax());
  } else if (o.has("relax") && !o.raw("relax").is_boolean()) {
    o.fail(o.path("relax"), "expected true, false or {\"contact_radius_mm\": r}");
  } else {
    p.relax = o.boolean("relax", false);
  }
  if (o.has("stripes")) {
    const json& st = o.raw("stripes");
    if (!st.is_array() || st.empty()) o.fail(o.path("stripes"), "expected a non-empty array of {\"rows\": N, \"albedo\": [r, g, b]}");
    for (size_t i = 0; i < st.size(); ++i) {
      Obj so(st[i], o.path("stripes") + "/" + std::to_string(i), sc.file.string());
      FiberObject::Stripe stripe;
      readParams(so, stripe, keys::stripe());
      p.stripes.push_back(stripe);
    }
  }
  if (o.has("btf")) {
    Obj bo(o.raw("btf"), o.path("btf"), sc.file.string());
    p.btf.model = readBtfModel(bo, sc);
    readParams(bo, p.btf, keys::btfLod());
  }
  readFiberCommon(o, sc);
}

void readGround(Obj o, Scene& sc) {
  o.str("type", "ground");
  sc.ground.enabled = true;
  readParams(o, sc.ground, keys::ground());
}

LightSpec readLight(Obj o) {
  LightSpec l;
  std::string type = o.str("type", "", {"sun", "environment", "sphere"});
  if (type.empty()) o.fail(o.path("type"), "expected a light type: sun, environment or sphere");
  if (type == "sun") {
    l.type = LightSpec::Type::Sun;
    readParams(o, l, keys::sun());
    if (l.direction.norm() < 1e-9) o.fail(o.path("direction"), "expected a non-zero direction toward the sun");
    l.direction.normalize();
  } else if (type == "environment") {
    l.type = LightSpec::Type::Environment;
    readParams(o, l, keys::environment());
  } else {
    l.type = LightSpec::Type::Sphere;
    readParams(o, l, keys::sphere());
  }
  return l;
}

}  // namespace

Rgb FiberObject::rowAlbedo(int row) const {
  if (stripes.empty()) return albedo;
  int period = 0;
  for (const Stripe& s : stripes) period += s.rows;
  int k = row % period;
  for (const Stripe& s : stripes) {
    if (k < s.rows) return s.albedo;
    k -= s.rows;
  }
  return albedo;
}

Eigen::Vector3d FiberObject::centre() const {
  if (kind == Kind::StraightYarn) return Eigen::Vector3d::Zero();
  return Eigen::Vector3d(0.5 * cols * stitchWidthMm, 0.5 * rows * stitchHeightMm, 0);
}

float fiberExtinctionScale(const YarnParams& yarn, double densityScale) {
  return float(densityScale * 2.0 / std::sqrt(yarn.fiberRadiusX * yarn.fiberRadiusY));
}

FiberMaterial FiberObject::material() const {
  FiberMaterial m;
  m.albedo = albedo;
  m.roughness = roughness;
  m.phase = phaseFunction;
  m.isotropicExtinction = isotropicExtinction;
  m.extinctionScale = fiberExtinctionScale(yarn, densityScale);
  return m;
}

RenderSpec Scene::renderSpec() const {
  RenderSpec r;
  r.camera = camera;
  r.lights = lights;
  r.film = film;
  r.integrator = integrator;
  r.ground = ground;
  r.fibers = object.material();
  return r;
}

Scene parseScene(const std::string& text, const std::filesystem::path& file) {
  Scene sc;
  sc.file = file;
  const std::string fname = file.string();
  const json root = parseJson(text, fname);
  sc.hash = fnv1a(root.dump());
  Obj top(root, "", fname);

  if (top.has("camera")) {
    Obj c(top.raw("camera"), "/camera", fname);
    readParams(c, sc.camera, keys::camera());
    if (c.has("resolution")) {
      const json& r = c.raw("resolution");
      if (!r.is_array() || r.size() != 2 || !r[0].is_number_integer() || !r[1].is_number_integer())
        c.fail("/camera/resolution", "expected [width, height] as two integers");
      // Read exactly: 4294967360 is out of range, not 64 modulo 2^32.
      sc.camera.width = int(jsonInteger(r[0], fname, "/camera/resolution/0", 1, 16384, "a width"));
      sc.camera.height = int(jsonInteger(r[1], fname, "/camera/resolution/1", 1, 16384, "a height"));
    }
    Eigen::Vector3d fwd = sc.camera.target - sc.camera.position;
    if (fwd.norm() < 1e-9) c.fail("/camera/target", "expected a target different from the position");
    if (fwd.normalized().cross(sc.camera.up).norm() < 1e-6) c.fail("/camera/up", "expected an up vector not parallel to the view direction");
  }

  if (top.has("film")) {
    Obj f(top.raw("film"), "/film", fname);
    readParams(f, sc.film, keys::film());
  }

  if (top.has("integrator")) {
    Obj in(top.raw("integrator"), "/integrator", fname);
    readParams(in, sc.integrator, keys::integrator());
  }

  if (top.has("lights")) {
    const json& ls = top.raw("lights");
    if (!ls.is_array()) top.fail("/lights", "expected an array of lights");
    for (size_t i = 0; i < ls.size(); ++i) sc.lights.push_back(readLight(Obj(ls[i], "/lights/" + std::to_string(i), fname)));
  }
  if (sc.lights.empty()) top.fail("/lights", "expected at least one light");

  if (!top.has("objects")) top.fail("/objects", "expected an array of objects with one knit_patch or straight_yarn");
  const json& objs = top.raw("objects");
  if (!objs.is_array()) top.fail("/objects", "expected an array of objects");
  int fiberObjects = 0, grounds = 0;
  for (size_t i = 0; i < objs.size(); ++i) {
    std::string ptr = "/objects/" + std::to_string(i);
    const json& o = objs[i];
    if (!o.is_object() || !o.contains("type") || !o["type"].is_string())
      throw InputError(fname, ptr + "/type", "expected an object with a type: knit_patch, straight_yarn, btf_surface or ground");
    std::string type = o["type"].get<std::string>();
    if (type == "knit_patch" || type == "straight_yarn") {
      if (++fiberObjects > 1) throw InputError(fname, ptr, "expected a single knit_patch or straight_yarn per scene");
      if (type == "knit_patch") readPatch(Obj(o, ptr, fname), sc);
      else readStraightYarn(Obj(o, ptr, fname), sc);
    } else if (type == "btf_surface") {
      readBtfSurface(Obj(o, ptr, fname), sc);
    } else if (type == "ground") {
      if (++grounds > 1) throw InputError(fname, ptr, "expected at most one ground per scene");
      readGround(Obj(o, ptr, fname), sc);
    } else {
      throw InputError(fname, ptr + "/type", "expected knit_patch, straight_yarn, btf_surface or ground, got '" + type + "'");
    }
  }
  if (fiberObjects == 0) top.fail("/objects", "expected one object of type knit_patch or straight_yarn");
  top.finish();
  return sc;
}

Scene loadScene(const std::filesystem::path& file) {
  return parseScene(readTextFile(file, "scene file"), file);
}

}  // namespace knit
