#include "scene/btf.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numeric>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/npy.h"
#include "core/json_object.h"
#include "core/text_file.h"
#include "render/image_io.h"

namespace knit {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {
Eigen::Vector3d fromAngles(double thetaDeg, double phiDeg) {
  const double t = thetaDeg * M_PI / 180, p = phiDeg * M_PI / 180;
  return Eigen::Vector3d(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
}

double thetaDeg(const Eigen::Vector3d& w) { return std::acos(std::clamp(w.z(), -1.0, 1.0)) * 180 / M_PI; }
double phiDeg(const Eigen::Vector3d& w) { return std::atan2(w.y(), w.x()) * 180 / M_PI; }
}  // namespace

std::vector<Eigen::Vector3d> ubo2014Directions() {
  const double inclination[] = {0, 11, 23.5, 30, 37.5, 45, 52.5, 60, 67.5, 75};
  const int count[] = {1, 6, 12, 12, 12, 18, 18, 24, 24, 24};
  const double offset[] = {0, 15, 0, 15, 0, 0, 7.5, 0, 7.5, 0};
  std::vector<Eigen::Vector3d> d;
  for (int r = 0; r < 10; ++r)
    for (int i = 0; i < count[r]; ++i) d.push_back(fromAngles(inclination[r], offset[r] + 360.0 * i / count[r]));
  return d;
}

std::vector<Eigen::Vector3d> fibonacciDirections(int n, double maxThetaDeg) {
  const double golden = (1 + std::sqrt(5.0)) / 2, zMin = std::cos(maxThetaDeg * M_PI / 180);
  std::vector<Eigen::Vector3d> d;
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (i + 0.5) * (1 - zMin) / n, r = std::sqrt(std::max(0.0, 1 - z * z));
    const double phi = 2 * M_PI * std::fmod(i / golden, 1.0);
    d.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  return d;
}

uint64_t btfSpecHash(const BtfSpec& spec) {
  json j;
  j["directions"] = spec.directionSet;
  j["count"] = spec.directions.size();
  j["max_theta_deg"] = spec.maxThetaDeg;
  j["texels"] = spec.texels;
  j["spp"] = spec.spp;
  j["seed"] = spec.seed;
  j["margin_mm"] = spec.marginMm;
  return fnv1a(j.dump(), spec.scene.hash);
}

BtfSpec loadBtfSpec(const fs::path& file) {
  BtfSpec spec;
  spec.file = file;
  const std::string fname = file.string();
  const json root = parseJson(readTextFile(file, "BTF capture spec"), fname);
  if (!root.is_object()) throw InputError(fname, "", "expected a JSON object with \"scene\" and the capture's settings");
  JsonObject top(root, "", fname);
  if (!top.has("scene") || !top.raw("scene").is_string())
    top.fail("/scene", "expected the path of the material's scene file (a knit_patch)");
  spec.scenePath = top.raw("scene").get<std::string>();
  if (spec.scenePath.is_relative()) spec.scenePath = file.parent_path() / spec.scenePath;
  if (top.has("directions")) {
    const json& d = top.raw("directions");
    if (d.is_string()) {
      if (d.get<std::string>() != "ubo2014")
        top.fail("/directions", "expected \"ubo2014\" or {\"fibonacci\": N, \"max_theta_deg\": T}, got '" + d.get<std::string>() + "'");
    } else if (d.is_object()) {
      JsonObject o(d, "/directions", fname);
      if (!o.has("fibonacci")) o.fail("/directions/fibonacci", "expected the number of directions");
      const int n = o.integer("fibonacci", 0, 1, 400);
      spec.maxThetaDeg = o.num("max_theta_deg", 75, 0, 89, true, false);
      spec.directionSet = "fibonacci";
      spec.directions = fibonacciDirections(n, spec.maxThetaDeg);
      o.finish();
    } else {
      top.fail("/directions", "expected \"ubo2014\" or {\"fibonacci\": N, \"max_theta_deg\": T}");
    }
  }
  if (spec.directions.empty()) spec.directions = ubo2014Directions();
  spec.texels = top.integer("texels", spec.texels, 1, 512);
  spec.spp = top.integer("spp", spec.spp, 1, 1 << 16);
  spec.seed = top.u64("seed", spec.seed);
  if (top.has("margin_mm")) {
    const json& m = top.raw("margin_mm");
    if (!(m.is_string() && m.get<std::string>() == "auto")) spec.marginMm = top.num("margin_mm", 0, 0, 200, true, false);
  }
  top.finish();

  if (!fs::exists(spec.scenePath))
    throw InputError(fname, "/scene", "scene file '" + spec.scenePath.string() + "' does not exist");
  spec.scene = loadScene(spec.scenePath);
  if (spec.scene.object.kind != FiberObject::Kind::KnitPatch)
    throw InputError(spec.scenePath.string(), spec.scene.object.pointer, "expected a knit_patch: a BTF is captured of a knit material");
  spec.files.push_back(spec.scenePath);
  for (const auto& f : spec.scene.files) spec.files.push_back(f);
  spec.hash = btfSpecHash(spec);
  return spec;
}

BtfLayout btfLayout(const BtfSpec& spec) {
  const FiberObject& obj = spec.scene.object;
  BtfLayout L;
  L.tileCols = obj.repeat.repeatWidth();
  L.tileRows = obj.repeat.repeatHeight();
  if (!obj.stripes.empty()) {
    int period = 0;
    for (const auto& s : obj.stripes) period += s.rows;
    L.tileRows = std::lcm(L.tileRows, period);
  }
  const double w = L.tileCols * obj.stitchWidthMm, h = L.tileRows * obj.stitchHeightMm;
  if (w >= h) {
    L.nx = spec.texels;
    L.ny = std::max(1, int(std::lround(spec.texels * h / w)));
  } else {
    L.ny = spec.texels;
    L.nx = std::max(1, int(std::lround(spec.texels * w / h)));
  }
  L.texelX = w / L.nx;
  L.texelY = h / L.ny;
  // The yarn envelope's extent in z (StitchMesh::stitchBounds: the loop depth and the yarn
  // radius), and the lowest surface a ray reaches.
  const double envelope = obj.loopShape().depth + obj.yarn.yarnRadius();
  L.zTop = envelope;
  L.zLow = std::min(-envelope, spec.scene.ground.enabled ? spec.scene.ground.heightMm : -envelope);
  double maxTheta = 0;
  for (const auto& d : spec.directions) maxTheta = std::max(maxTheta, std::acos(std::clamp(d.z(), -1.0, 1.0)));
  L.marginMm = spec.marginMm > 0 ? spec.marginMm : (2 * std::abs(L.zLow) + L.zTop) * std::tan(maxTheta);
  L.repeatsX = int(std::ceil(L.marginMm / w - 1e-9));
  L.repeatsY = int(std::ceil(L.marginMm / h - 1e-9));
  L.origin = Eigen::Vector2d(L.repeatsX * w, L.repeatsY * h);
  return L;
}

Scene btfScene(const BtfSpec& spec, const BtfLayout& L) {
  Scene sc = spec.scene;
  FiberObject& obj = sc.object;
  obj.cols = (2 * L.repeatsX + 1) * L.tileCols;
  obj.rows = (2 * L.repeatsY + 1) * L.tileRows;
  if (obj.voxelSizeMm <= 0) obj.voxelSizeMm = std::clamp(std::min(L.texelX, L.texelY), 0.005, 1.0);
  // A camera high over the patch that sees all of it, so that no row is culled.
  const Eigen::Vector3d c = obj.centre();
  const double half = 0.5 * std::hypot(obj.cols * obj.stitchWidthMm, obj.rows * obj.stitchHeightMm) + 4;
  const double dist = 1000;
  sc.camera.position = c + Eigen::Vector3d(0, 0, dist);
  sc.camera.target = c;
  sc.camera.up = Eigen::Vector3d(0, 1, 0);
  sc.camera.fovDeg = 2 * std::atan(half / (dist - L.zTop)) * 180 / M_PI;
  sc.camera.width = sc.camera.height = 64;
  sc.lights.clear();
  for (const auto& d : spec.directions) {
    LightSpec l;
    l.type = LightSpec::Type::Sun;
    l.direction = d;
    l.color = Rgb::Ones();
    sc.lights.push_back(l);
  }
  sc.integrator.spp = spec.spp;
  sc.integrator.seed = spec.seed;
  return sc;
}

BtfView btfView(const BtfSpec& spec, const BtfLayout& L, int v) {
  BtfView view;
  view.direction = spec.directions[v];
  view.origin = L.origin;
  view.texelX = L.texelX;
  view.texelY = L.texelY;
  view.nx = L.nx;
  view.ny = L.ny;
  // Above the yarn envelope and the ground; renderBtfView starts rays above the medium's top too.
  view.zStart = L.zTop + 0.5;
  view.stream = uint64_t(v) * uint64_t(L.nx) * uint64_t(L.ny);
  return view;
}

double btfBytes(const BtfSpec& spec, const BtfLayout& L) {
  const double n = double(spec.directions.size());
  return 2.0 * n * n * L.nx * L.ny * 3 * sizeof(float);
}

namespace {
constexpr char kPartMagic[8] = {'K', 'N', 'I', 'T', 'B', 'T', 'F', '1'};

fs::path partFile(const fs::path& dir, int v) {
  char name[32];
  std::snprintf(name, sizeof name, "view_%03d.bin", v);
  return dir / name;
}

struct PartHeader {
  char magic[8];
  uint64_t hash;
  int32_t views, lights, nx, ny, view, pad;
};

// Reads view v's part into the BTF if it is there and from this spec; false if absent.
bool readPart(const fs::path& file, uint64_t hash, int v, Btf& btf) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  PartHeader h{};
  in.read(reinterpret_cast<char*>(&h), sizeof h);
  if (!in || std::memcmp(h.magic, kPartMagic, 8) != 0)
    throw InputError(file.string(), "", "is not a view of a BTF capture; remove it, or the folder, to start over");
  if (h.hash != hash || h.views != btf.views || h.lights != btf.lights || h.nx != btf.nx || h.ny != btf.ny || h.view != v)
    throw InputError(file.string(), "",
                     "holds a view of another capture (the spec or its scene changed); remove the folder to start over");
  const size_t n = size_t(btf.lights) * btf.nx * btf.ny * 3;
  in.read(reinterpret_cast<char*>(&btf.values[btf.index(v, 0, 0, 0)]), std::streamsize(n * sizeof(float)));
  in.read(reinterpret_cast<char*>(&btf.variance[btf.index(v, 0, 0, 0)]), std::streamsize(n * sizeof(float)));
  if (!in) throw InputError(file.string(), "", "is truncated; remove it to render the view again");
  return true;
}

void writePart(const fs::path& file, uint64_t hash, int v, const Btf& btf) {
  AtomicFile out(file);
  out.write([&](const fs::path& temp) {
    std::ofstream os(temp, std::ios::binary);
    PartHeader h{};
    std::memcpy(h.magic, kPartMagic, 8);
    h.hash = hash;
    h.views = btf.views;
    h.lights = btf.lights;
    h.nx = btf.nx;
    h.ny = btf.ny;
    h.view = v;
    os.write(reinterpret_cast<const char*>(&h), sizeof h);
    const size_t n = size_t(btf.lights) * btf.nx * btf.ny * 3;
    os.write(reinterpret_cast<const char*>(&btf.values[btf.index(v, 0, 0, 0)]), std::streamsize(n * sizeof(float)));
    os.write(reinterpret_cast<const char*>(&btf.variance[btf.index(v, 0, 0, 0)]), std::streamsize(n * sizeof(float)));
    if (!os.flush()) throw std::runtime_error("write failed");
  });
  out.commit();
}
}  // namespace

Btf captureBtf(const BtfSpec& spec, const BtfLayout& L, const Scene& scene, const FiberVolume& volume,
               const BtfCaptureOptions& opt, BtfCaptureStats* stats) {
  Btf btf;
  btf.views = btf.lights = int(spec.directions.size());
  btf.nx = L.nx;
  btf.ny = L.ny;
  const size_t total = size_t(btf.views) * btf.lights * btf.nx * btf.ny * 3;
  btf.values.assign(total, 0.f);
  btf.variance.assign(total, 0.f);
  BtfCaptureStats st;
  std::vector<bool> done(btf.views, false);
  if (!opt.partsDir.empty()) {
    if (fs::exists(opt.partsDir) && !fs::is_directory(opt.partsDir))
      throw InputError(opt.partsDir.string(), "", "expected the folder of a capture's finished views, found a file");
    for (int v = 0; v < btf.views; ++v)
      if (fs::exists(partFile(opt.partsDir, v))) {
        done[v] = readPart(partFile(opt.partsDir, v), spec.hash, v, btf);
        st.viewsResumed += done[v];
      }
    fs::create_directories(opt.partsDir);
  }
  int rendered = 0;
  // The fraction is of the views this run renders, so that the ETA is right for a resumed run.
  const int toRender = btf.views - st.viewsResumed;
  const std::string stage = st.viewsResumed ? "btf (" + std::to_string(st.viewsResumed) + " views resumed)" : "btf";
  const auto t0 = std::chrono::steady_clock::now();
  for (int v = 0; v < btf.views; ++v) {
    if (done[v]) continue;
    RenderOptions ro;
    ro.threads = opt.threads;
    if (opt.progress)
      ro.progress = [&](const std::string&, double f) {
        return opt.progress(stage, (rendered + f) / toRender);
      };
    RenderStats rs;
    std::vector<Rgb> variance;
    const std::vector<Rgb> values = renderBtfView(scene.renderSpec(), volume, btfView(spec, L, v), ro, &variance, &rs);
    const size_t plane = size_t(btf.nx) * btf.ny;
    for (int l = 0; l < btf.lights; ++l)
      for (size_t t = 0; t < plane; ++t)
        for (int c = 0; c < 3; ++c) {
          btf.values[btf.index(v, l, 0, 0) + 3 * t + c] = values[l * plane + t][c];
          btf.variance[btf.index(v, l, 0, 0) + 3 * t + c] = variance[l * plane + t][c];
        }
    st.paths += rs.paths;
    st.nonFinite += rs.nonFinite;
    if (!opt.partsDir.empty()) writePart(partFile(opt.partsDir, v), spec.hash, v, btf);
    ++rendered;
    if (opt.progress && !opt.progress(stage, double(rendered) / toRender)) throw Cancelled{};
  }
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = st;
  return btf;
}

void writeBtfNpy(const fs::path& file, const Btf& btf, bool variance) {
  std::ofstream os(file, std::ios::binary);
  writeNpyFloat32(os, {size_t(btf.views), size_t(btf.lights), size_t(btf.ny), size_t(btf.nx), 3},
                  (variance ? btf.variance : btf.values).data());
  if (!os.flush()) throw std::runtime_error(file.string() + ": write failed");
}

void writeBtfExr(const fs::path& file, const Btf& btf, const std::map<std::string, std::string>& meta) {
  Film atlas;
  atlas.width = btf.nx * btf.lights;
  atlas.height = btf.ny * btf.views;
  atlas.pixels.assign(size_t(atlas.width) * atlas.height, Rgb::Zero());
  for (int v = 0; v < btf.views; ++v)
    for (int l = 0; l < btf.lights; ++l)
      for (int y = 0; y < btf.ny; ++y)
        for (int x = 0; x < btf.nx; ++x) {
          const float* p = &btf.values[btf.index(v, l, y, x)];
          atlas.at(l * btf.nx + x, v * btf.ny + y) = Rgb(p[0], p[1], p[2]);
        }
  writeExr(file, atlas, meta);
}

namespace {
// Up to 10 direction indices: the first of each inclination ring (ubo2014), else evenly spaced.
std::vector<int> previewIndices(const BtfSpec& spec) {
  std::vector<int> idx;
  const int n = int(spec.directions.size());
  if (spec.directionSet == "ubo2014") {
    double last = -1;
    for (int i = 0; i < n; ++i) {
      const double t = thetaDeg(spec.directions[i]);
      if (std::abs(t - last) > 1e-6) idx.push_back(i);
      last = t;
    }
    return idx;
  }
  const int k = std::min(n, 10);
  for (int i = 0; i < k; ++i) idx.push_back(int(std::lround(double(i) * (n - 1) / std::max(1, k - 1))));
  idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
  return idx;
}
}  // namespace

void writeBtfPreview(const fs::path& file, const Btf& btf, const BtfSpec& spec) {
  const std::vector<int> idx = previewIndices(spec);
  // Tiles drawn at least 64 pixels across (nearest texel), 2 pixels apart.
  const int k = int(idx.size()), gap = 2, zoom = std::max(1, (64 + btf.nx - 1) / btf.nx);
  const int tw = btf.nx * zoom, th = btf.ny * zoom;
  Film sheet;
  sheet.width = k * (tw + gap) - gap;
  sheet.height = k * (th + gap) - gap;
  sheet.pixels.assign(size_t(sheet.width) * sheet.height, Rgb::Zero());
  // Exposure: the sheet's mean brought to 0.18 before the tone curve.
  double sum = 0;
  size_t count = 0;
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < k; ++b)
      for (int y = 0; y < th; ++y)
        for (int x = 0; x < tw; ++x) {
          const float* p = &btf.values[btf.index(idx[a], idx[b], y / zoom, x / zoom)];
          sheet.at(b * (tw + gap) + x, a * (th + gap) + y) = Rgb(p[0], p[1], p[2]);
          sum += (p[0] + p[1] + p[2]) / 3.0;
          ++count;
        }
  const double mean = count ? sum / count : 0;
  const double ev = mean > 0 ? std::log2(0.18 / mean) : 0;
  writePng(file, sheet, std::clamp(ev, -20.0, 20.0), {{"Software", "knitrender --btf"}});
}

std::string btfDescription(const BtfSpec& spec, const BtfLayout& L, const Scene& scene, const Btf& btf,
                           const BtfCaptureStats& stats, double voxelSizeMm) {
  json j;
  j["format"] = "knit-btf-1";
  j["layout"] = "value[view][light][row][column][rgb], float32; row 0 at the tile's top (largest y)";
  j["value"] = "L_o / E: radiance toward the view per unit irradiance normal to the light (the light's cosine included)";
  j["views"] = btf.views;
  j["lights"] = btf.lights;
  j["texels"] = {btf.nx, btf.ny};
  j["texel_mm"] = {L.texelX, L.texelY};
  j["tile_stitches"] = {L.tileCols, L.tileRows};
  j["tile_origin_mm"] = {L.origin.x(), L.origin.y()};
  j["patch_stitches"] = {scene.object.cols, scene.object.rows};
  j["margin_mm"] = L.marginMm;
  j["direction_set"] = spec.directionSet;
  json dirs = json::array(), angles = json::array();
  for (const auto& d : spec.directions) {
    dirs.push_back({d.x(), d.y(), d.z()});
    angles.push_back({thetaDeg(d), phiDeg(d)});
  }
  j["directions"] = dirs;
  j["directions_deg"] = angles;
  j["spp"] = spec.spp;
  j["seed"] = spec.seed;
  j["scene"] = spec.scenePath.filename().string();
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016llx", (unsigned long long)spec.hash);
  j["spec_hash"] = hash;
  j["pattern"] = scene.object.patternName;
  j["voxel_size_mm"] = voxelSizeMm;
  j["render_time_s"] = stats.seconds;
  j["views_resumed"] = stats.viewsResumed;
  j["nonfinite_samples"] = stats.nonFinite;
  double sum = 0, var = 0;
  for (size_t i = 0; i < btf.values.size(); ++i) {
    sum += btf.values[i];
    var += btf.variance[i];
  }
  const double n = double(std::max<size_t>(1, btf.values.size()));
  j["mean_value"] = sum / n;
  j["rms_standard_error"] = std::sqrt(var / n);
  return j.dump(1) + "\n";
}

}  // namespace knit
