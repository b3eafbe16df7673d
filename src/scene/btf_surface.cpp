#include "scene/btf_surface.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "core/error.h"
#include "neural/neural_btf.h"

namespace knit {
namespace {

/// The tile a BTF of this patch must have: the pattern repeat, its rows with the stripes'
/// period (as btfLayout cuts it).
Eigen::Vector2d repeatSize(const FiberObject& obj, int& cols, int& rows) {
  cols = obj.repeat.repeatWidth();
  rows = obj.repeat.repeatHeight();
  if (!obj.stripes.empty()) {
    int period = 0;
    for (const auto& s : obj.stripes) period += s.rows;
    rows = std::lcm(rows, period);
  }
  return {cols * obj.stitchWidthMm, rows * obj.stitchHeightMm};
}

}  // namespace

static BtfSurface surfaceOf(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, std::shared_ptr<const NeuralBtf> model);

LevelOfDetail chooseLevelOfDetail(const Scene& scene, double texelXMm, double texelYMm) {
  const FiberObject& obj = scene.object;
  LevelOfDetail lod;
  int cols, rows;
  const Eigen::Vector2d rep = repeatSize(obj, cols, rows);
  lod.repeatMm = rep.minCoeff();
  lod.texelMm = std::max(texelXMm, texelYMm);
  // Rays through a 33 x 33 grid of the film (its corners and edges included) meet the patch's
  // rectangle; the nearest hit gives the finest footprint the patch is seen at.
  const CameraSpec& c = scene.camera;
  const Eigen::Vector3d fwd = (c.target - c.position).normalized(), right = fwd.cross(c.up).normalized(),
                        up = right.cross(fwd);
  const double tanHalf = std::tan(c.fovDeg * M_PI / 360.0), aspect = double(c.width) / c.height;
  const double W = obj.cols * obj.stitchWidthMm, H = obj.rows * obj.stitchHeightMm;
  double nearest = INFINITY;
  constexpr int kGrid = 33;
  for (int j = 0; j < kGrid; ++j)
    for (int i = 0; i < kGrid; ++i) {
      const double x = (2.0 * i / (kGrid - 1) - 1) * tanHalf * aspect, y = (1 - 2.0 * j / (kGrid - 1)) * tanHalf;
      const Eigen::Vector3d d = (fwd + x * right + y * up).normalized();
      if (d.z() == 0) continue;
      const double t = -c.position.z() / d.z();
      if (!(t > 0)) continue;
      const Eigen::Vector3d p = c.position + t * d;
      if (p.x() < 0 || p.x() > W || p.y() < 0 || p.y() > H) continue;
      nearest = std::min(nearest, t);
    }
  // The patch's corner nearest to the camera's foot, where it is in view, may be nearer than
  // the grid's rays.
  lod.visible = std::isfinite(nearest);
  if (lod.visible) {
    const Eigen::Vector3d foot(std::clamp(c.position.x(), 0.0, W), std::clamp(c.position.y(), 0.0, H), 0.0);
    const Eigen::Vector3d toFoot = foot - c.position;
    const double along = toFoot.normalized().dot(fwd);
    const double px = toFoot.normalized().dot(right) / along, py = toFoot.normalized().dot(up) / along;
    if (along > 0 && std::abs(px) <= tanHalf * aspect && std::abs(py) <= tanHalf) nearest = std::min(nearest, toFoot.norm());
    lod.distanceMm = nearest;
    lod.footprintMm = nearest * 2 * tanHalf / c.height;
  }
  switch (obj.btf.mode) {
    case FiberObject::BtfLod::Mode::Volume:
      lod.forced = true;
      lod.surface = false;
      break;
    case FiberObject::BtfLod::Mode::Surface:
      lod.forced = true;
      lod.surface = true;
      break;
    case FiberObject::BtfLod::Mode::Auto:
      lod.surface = !lod.visible || lod.footprintMm >= obj.btf.switchTexels * lod.texelMm;
      break;
  }
  return lod;
}

BtfSurface btfSurfaceFor(const Scene& scene, std::shared_ptr<const NeuralBtf> model) {
  const FiberObject& obj = scene.object;
  const std::string file = scene.file.string(), key = obj.pointer + "/btf/model";
  if (obj.kind != FiberObject::Kind::KnitPatch) throw InputError(file, obj.pointer + "/btf", "a BTF surface draws a knit_patch");
  if (obj.irregularity.stitchJitter > 0 || obj.irregularity.rowJitter > 0)
    throw InputError(file, key, "the BTF holds the regular material; a patch with irregularity is drawn as a volume (btf.lod \"volume\")");
  int cols, rows;
  const Eigen::Vector2d rep = repeatSize(obj, cols, rows);
  const double tw = model->nx() * model->texelX(), th = model->ny() * model->texelY();
  if (std::abs(tw - rep.x()) > 1e-3 * rep.x() || std::abs(th - rep.y()) > 1e-3 * rep.y()) {
    char why[300];
    std::snprintf(why, sizeof why,
                  "the BTF's tile is %.3f x %.3f mm; this patch repeats every %d x %d stitches of %.3f x %.3f mm (%.3f x %.3f mm): "
                  "capture the BTF of this material (knitrender --btf)",
                  tw, th, cols, rows, obj.stitchWidthMm, obj.stitchHeightMm, rep.x(), rep.y());
    throw InputError(file, key, why);
  }
  // The capture cut its tile at a whole number of repeats from its patch's corner (btfLayout),
  // so the tiles start at this patch's corner too.
  return surfaceOf(Eigen::Vector2d(0, 0), Eigen::Vector2d(obj.cols * obj.stitchWidthMm, obj.rows * obj.stitchHeightMm), model);
}

BtfSurface btfSurfaceFor(const BtfSurfaceSpec& spec, std::shared_ptr<const NeuralBtf> model) {
  const double sw = model->nx() * model->texelX() / model->tileCols(), sh = model->ny() * model->texelY() / model->tileRows();
  return surfaceOf(spec.originMm, spec.originMm + Eigen::Vector2d(spec.cols * sw, spec.rows * sh), model);
}

static BtfSurface surfaceOf(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, std::shared_ptr<const NeuralBtf> model) {
  BtfSurface s;
  s.lo = lo;
  s.hi = hi;
  s.tileOrigin = lo;
  s.nx = model->nx();
  s.ny = model->ny();
  s.texelX = model->texelX();
  s.texelY = model->texelY();
  s.evaluate = [model](const std::vector<BtfQuery>& queries, std::vector<Rgb>& out) {
    std::vector<NeuralBtf::Query> q(queries.size());
    for (size_t i = 0; i < queries.size(); ++i) q[i] = {queries[i].texel, queries[i].light, queries[i].view};
    const auto v = model->evaluate(q);
    out.resize(v.size());
    for (size_t i = 0; i < v.size(); ++i) out[i] = Rgb(v[i][0], v[i][1], v[i][2]);
  };
  return s;
}

std::string describeLevelOfDetail(const LevelOfDetail& lod) {
  char line[300];
  if (!lod.visible)
    std::snprintf(line, sizeof line, "%s: the patch is out of view", lod.surface ? "BTF surface" : "volume");
  else
    std::snprintf(line, sizeof line, "%s (%s): a pixel covers %.3f mm at %.0f mm, %.2f texels of %.3f mm, %.3f repeats",
                  lod.surface ? "BTF surface" : "volume", lod.forced ? "btf.lod forces it" : "btf.lod auto", lod.footprintMm,
                  lod.distanceMm, lod.footprintMm / lod.texelMm, lod.texelMm, lod.footprintMm / lod.repeatMm);
  return line;
}

}  // namespace knit
