#include "scene/fiber_object.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <type_traits>

#include "core/budget.h"
#include "core/random.h"
#include "stitch/centerline.h"
#include "stitch/loops.h"
#include "stitch/relax.h"
#include "stitch/stitch_mesh.h"
#include "yarn/flyaways.h"
#include "yarn/generator.h"

namespace knit {
namespace {
double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The largest distance of a straight yarn's fiber points from its axis (z).
double axisRadius(const FiberSet& straight) {
  double r2 = 0;
  for (const auto& f : straight)
    for (const auto& q : f.points) r2 = std::max(r2, double(q.x()) * q.x() + double(q.y()) * q.y());
  return std::sqrt(r2);
}

void count(const FiberSet& fibers, const FlyawayStats& fly, BuildStats& st) {
  st.fibers += fibers.size();
  st.flyaways += size_t(fly.loops + fly.hairs);
  for (const auto& f : fibers) st.fiberVertices += f.points.size();
  st.fiberVolumeMm3 += totalVolume(fibers);
}
}  // namespace

double objectVoxelSize(const Scene& sc) {
  if (sc.object.voxelSizeMm > 0) return sc.object.voxelSizeMm;
  double dist = (sc.object.centre() - sc.camera.position).norm();
  double footprint = 2 * dist * std::tan(sc.camera.fovDeg * M_PI / 360.0) / sc.camera.height;
  return std::clamp(footprint, 0.005, 1.0);
}

namespace {

// The rows with a stitch in (or just outside) the camera's view, and the box outside which
// their fibers are not needed.
struct VisibleRows {
  std::vector<bool> seen;
  Eigen::Vector3d clipLo, clipHi;
};

VisibleRows visibleRows(const Scene& sc, const Pattern& pattern, const LoopShape& shape, const PatchWarp& warp) {
  const FiberObject& obj = sc.object;
  const StitchMesh mesh = buildStitchMesh(pattern, obj.stitchWidthMm, obj.stitchHeightMm);
  const ViewFrustum frustum = ViewFrustum::perspective(sc.camera.position, sc.camera.target, sc.camera.up, sc.camera.fovDeg,
                                                       double(sc.camera.width) / sc.camera.height);
  VisibleRows v;
  v.seen.assign(pattern.rows, false);
  const double margin = std::max(obj.stitchWidthMm, obj.stitchHeightMm) + warp.maxDisplacement();
  v.clipLo = Eigen::Vector3d::Constant(1e30);
  v.clipHi = Eigen::Vector3d::Constant(-1e30);
  Eigen::Vector3d lo, hi;
  for (int f : visibleStitches(mesh, shape, obj.yarn.yarnRadius(), frustum, margin)) {
    v.seen[mesh.faces[f].row] = true;
    mesh.stitchBounds(f, shape, obj.yarn.yarnRadius(), lo, hi);
    v.clipLo = v.clipLo.cwiseMin(lo);
    v.clipHi = v.clipHi.cwiseMax(hi);
  }
  // Only the fibers of those stitches (the view widened by a stitch keeps what casts
  // shadows into it, as the patch is a few mm thick) are voxelized, and 2 mm more for the
  // flyaways that reach into it.
  v.clipLo.array() -= 2.0 + warp.maxDisplacement();
  v.clipHi.array() += 2.0 + warp.maxDisplacement();
  return v;
}

// The patch pipeline up to the fibers: hands each batch of fibers (a straight yarn, or one
// row of a patch) to sink(fibers, lo, hi, row) with the box outside which they are not needed
// (unbounded for a straight yarn) and its row (-1 for a straight yarn), and fills st; the
// sink's time counts as secondsVoxelize. With `reach`, a patch's rows are first bounded,
// before any is handed on: reach[row] holds every point of the row's fibers that lies in the
// clip box (empty for a row not built).
template <class Sink>
void forEachFiberBatch(const Scene& sc, const ProgressFn& progress, BuildStats& st, std::vector<Eigen::AlignedBox3f>* reach,
                       Sink&& sink) {
  const FiberObject& obj = sc.object;
  FlyawayStats fly;

  if (obj.kind == FiberObject::Kind::StraightYarn) {
    // A yarn across the frame: the generator's +z axis laid along +x, centred on the origin.
    st.rows = st.cols = 1;
    if (progress && !progress("build", 0.0)) throw Cancelled{};
    auto t0 = std::chrono::steady_clock::now();
    FiberSet fibers = generateYarn(obj.yarn, obj.lengthMm, obj.yarn.seed, &fly);
    const float half = float(0.5 * obj.lengthMm);
    for (auto& f : fibers)
      for (auto& p : f.points) p = Eigen::Vector3f(p.z() - half, p.y(), -p.x());
    st.secondsYarn += since(t0);
    t0 = std::chrono::steady_clock::now();
    sink(fibers, Eigen::Vector3f::Constant(-1e30f), Eigen::Vector3f::Constant(1e30f), -1);
    st.secondsVoxelize += since(t0);
    st.yarnLengthMm = obj.lengthMm;
    count(fibers, fly, st);
  } else {
    const Pattern pattern = obj.pattern();
    const LoopShape shape = obj.loopShape();
    st.rows = pattern.rows;
    st.cols = pattern.cols;
    // Level of detail: only rows with a stitch in (or just outside) the view.
    const PatchWarp warp = obj.warp();
    const VisibleRows visible = visibleRows(sc, pattern, shape, warp);
    const std::vector<bool>& rowSeen = visible.seen;
    const Eigen::Vector3d clipLo = visible.clipLo, clipHi = visible.clipHi;
    // Relaxation of the rows that are generated, and one more on each side, so the first and
    // last of them are pressed by their neighbours as in the whole patch.
    std::unique_ptr<RelaxedPatch> relaxed;
    if (obj.relax) {
      const auto first = std::find(rowSeen.begin(), rowSeen.end(), true);
      const auto last = std::find(rowSeen.rbegin(), rowSeen.rend(), true);
      if (first != rowSeen.end()) {
        RelaxOptions ro;
        ro.yarnRadius = obj.relaxContactRadiusMm > 0 ? obj.relaxContactRadiusMm : contactRadiusFor(shape, obj.yarn.yarnRadius());
        const int r0 = std::max(0, int(first - rowSeen.begin()) - 1);
        const int r1 = std::min(pattern.rows, int(rowSeen.rend() - last) + 1);
        relaxed = std::make_unique<RelaxedPatch>(relaxPatch(pattern, shape, ro, r0, r1, progress));
        st.relaxed = true;
        st.relax = relaxed->stats;
      }
    }
    auto rowPoints = [&](int row) {
      std::vector<Eigen::Vector3d> points = relaxed ? relaxed->rowCenterline(row) : rowCenterline(pattern, shape, row);
      if (!warp.identity())
        for (auto& q : points) q.head<2>() = warp.apply(q.head<2>());
      return points;
    };
    if (reach) {
      // deformAlong puts a straight fiber's point (x, y, z) at C(z) + x N + y B, C(z) a convex
      // combination of two centerline points and N, B orthonormal: within the distance
      // sqrt(x^2 + y^2) of the centerline's bounding box. The straight yarn is generated
      // here and again when the row is built (the same seed), which costs a second yarn
      // generation but no memory.
      reach->assign(pattern.rows, Eigen::AlignedBox3f());
      const Eigen::AlignedBox3d clip(clipLo, clipHi);
      for (int row = 0; row < pattern.rows; ++row) {
        if (!rowSeen[row]) continue;
        const std::vector<Eigen::Vector3d> points = rowPoints(row);
        Eigen::AlignedBox3d box;
        for (const auto& q : points) box.extend(q);
        auto t0 = std::chrono::steady_clock::now();
        const FiberSet straight = generateYarn(obj.yarn, Centerline(points).length(), deriveSeed(obj.yarn.seed, uint64_t(row)));
        st.secondsYarn += since(t0);
        // 1 um more for the points' rounding to float.
        const double pad = axisRadius(straight) + 1e-3;
        box.min().array() -= pad;
        box.max().array() += pad;
        box = box.intersection(clip);
        if (!box.isEmpty()) (*reach)[row] = box.cast<float>();
      }
    }
    for (int row = 0; row < pattern.rows; ++row) {
      if (progress && !progress("build", double(row) / pattern.rows)) throw Cancelled{};
      if (!rowSeen[row]) {
        ++st.rowsCulled;
        continue;
      }
      Centerline centerline(rowPoints(row));
      auto t0 = std::chrono::steady_clock::now();
      FiberSet straight = generateYarn(obj.yarn, centerline.length(), deriveSeed(obj.yarn.seed, uint64_t(row)), &fly);
      st.secondsYarn += since(t0);
      t0 = std::chrono::steady_clock::now();
      FiberSet fibers = deformAlong(straight, centerline);
      st.secondsDeform += since(t0);
      t0 = std::chrono::steady_clock::now();
      sink(fibers, clipLo.cast<float>(), clipHi.cast<float>(), row);
      st.secondsVoxelize += since(t0);
      st.yarnLengthMm += centerline.length();
      count(fibers, fly, st);
    }
  }
}

// Lays the scene's fibers into a representation (the voxel medium or the curves): each row
// with its stripe's albedo where the patch is striped, then finish(target).
// The voxel medium finalizes, after each row, the blocks that no later row reaches, so its
// accumulators are those of a few rows at a time (FiberVolume::finalizeUnreached).
template <class Target, class Finish>
void layFibers(const Scene& sc, const ProgressFn& progress, BuildStats& st, Target& target, Finish&& finish) {
  constexpr bool streamed = std::is_same_v<Target, FiberVolume>;
  const bool striped = sc.object.kind == FiberObject::Kind::KnitPatch && !sc.object.stripes.empty();
  std::vector<Eigen::AlignedBox3f> reach;
  forEachFiberBatch(sc, progress, st, streamed ? &reach : nullptr,
                    [&](const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, int row) {
    if (striped)
      target.addFibers(fibers, lo, hi, sc.object.rowAlbedo(row).matrix());
    else
      target.addFibers(fibers, lo, hi);
    if constexpr (streamed)
      if (row >= 0 && !reach.empty()) target.finalizeUnreached(std::vector<Eigen::AlignedBox3f>(reach.begin() + row + 1, reach.end()));
  });
  auto t0 = std::chrono::steady_clock::now();
  finish(target);
  st.secondsVoxelize += since(t0);
  if (progress) progress("build", 1.0);
}

}  // namespace

FiberVolume buildFiberVolume(const Scene& sc, const ProgressFn& progress, BuildStats* stats) {
  BuildStats st;
  st.voxelSizeMm = objectVoxelSize(sc);
  FiberVolume volume(st.voxelSizeMm, sc.object.phaseFunction == PhaseKind::Sggx ||
                                         sc.object.phaseFunction == PhaseKind::SggxDiffuse);
  layFibers(sc, progress, st, volume, [](FiberVolume& v) { v.finalize(); });
  if (stats) *stats = st;
  return volume;
}

FiberCurves buildFiberCurves(const Scene& sc, const ProgressFn& progress, BuildStats* stats) {
  BuildStats st;
  FiberCurves curves;
  layFibers(sc, progress, st, curves, [](FiberCurves& c) { c.commit(); });
  if (stats) *stats = st;
  return curves;
}

}  // namespace knit

namespace knit {

BuildEstimate estimateBuild(const Scene& sc, double voxelSizeMm) {
  const FiberObject& obj = sc.object;
  BuildEstimate e;
  e.voxelSizeMm = voxelSizeMm;
  // A sample of the yarn laid along the object's own centerline (its first visible row, or
  // the straight yarn): its fiber vertices and touched blocks per mm, scaled by the length to
  // build. Loops that share blocks with their neighbours make this an upper estimate.
  constexpr double kSampleMm = 12;  // one to three stitches of a patch's loops
  std::vector<Eigen::Vector3d> sample;
  std::vector<Eigen::AlignedBox3d> rowBoxes;  // the built rows' centerlines
  std::vector<double> rowLengths;
  Eigen::AlignedBox3d clip;
  if (obj.kind == FiberObject::Kind::StraightYarn) {
    e.yarnLengthMm = e.longestBatchMm = obj.lengthMm;
    const double len = std::min(obj.lengthMm, kSampleMm);
    for (int i = 0; i <= 64; ++i) sample.emplace_back(len * i / 64, 0, 0);
  } else {
    const Pattern pattern = obj.pattern();
    const LoopShape shape = obj.loopShape();
    const VisibleRows visible = visibleRows(sc, pattern, shape, obj.warp());
    for (int row = 0; row < pattern.rows; ++row) {
      if (!visible.seen[row]) continue;
      const std::vector<Eigen::Vector3d> pts = rowCenterline(pattern, shape, row);
      const Centerline c(pts);
      Eigen::AlignedBox3d box;
      for (const auto& q : pts) box.extend(q);
      rowBoxes.push_back(box);
      rowLengths.push_back(c.length());
      e.yarnLengthMm += c.length();
      e.longestBatchMm = std::max(e.longestBatchMm, c.length());
      if (sample.empty()) {
        double len = 0;
        sample.push_back(pts[0]);
        for (size_t i = 1; i < pts.size() && len < kSampleMm; ++i) {
          len += (pts[i] - pts[i - 1]).norm();
          sample.push_back(pts[i]);
        }
      }
    }
    clip = Eigen::AlignedBox3d(visible.clipLo, visible.clipHi);
  }
  if (sample.size() < 2 || e.yarnLengthMm <= 0) return e;
  const Centerline centerline(std::move(sample));
  const FiberSet straight = generateYarn(obj.yarn, centerline.length(), obj.yarn.seed);
  const FiberSet fibers = deformAlong(straight, centerline);
  double vertices = 0;
  for (const auto& f : fibers) vertices += double(f.points.size());
  const double perMm = 1.0 / centerline.length();
  e.fiberVertices = vertices * perMm * e.yarnLengthMm;
  // A batch holds its straight fibers and their deformed copy (12-byte points).
  e.batchBytes = 2 * 12.0 * vertices * perMm * e.longestBatchMm + 64.0 * double(fibers.size());
  e.curvesBytes = e.fiberVertices * kCurveBytesPerVertex;
  if (voxelSizeMm > 0) {
    const bool tensors = obj.phaseFunction == PhaseKind::Sggx || obj.phaseFunction == PhaseKind::SggxDiffuse;
    const double blocksPerMm = double(FiberVolume::touchedBlocks(fibers, voxelSizeMm)) * perMm;
    e.blocks = blocksPerMm * e.yarnLengthMm;
    // The accumulators open at once (layFibers): a row's own, and those of the earlier rows
    // whose reach (the centerline's box widened by the fibers' distance from the axis, and by
    // a block for the blocks two boxes share) meets that of the row or a later one.
    double openMm = e.yarnLengthMm;
    if (!rowBoxes.empty()) {
      const double widen = axisRadius(straight) + FiberVolume::blockSide() * voxelSizeMm;
      for (auto& b : rowBoxes) {
        b.min().array() -= widen;
        b.max().array() += widen;
        b = b.intersection(clip);
      }
      const size_t n = rowBoxes.size();
      std::vector<size_t> lastMet(n);
      for (size_t i = 0; i < n; ++i) {
        lastMet[i] = i;
        for (size_t j = i + 1; j < n; ++j)
          if (!rowBoxes[i].intersection(rowBoxes[j]).isEmpty()) lastMet[i] = j;
      }
      openMm = 0;
      for (size_t r = 0; r < n; ++r) {
        double mm = rowLengths[r];
        for (size_t i = 0; i < r; ++i)
          if (lastMet[i] >= r) mm += rowLengths[i];
        openMm = std::max(openMm, mm);
      }
    }
    e.openBlocks = std::min(e.blocks, blocksPerMm * openMm);
    const bool albedo = !obj.stripes.empty();
    // At any moment o blocks are open and f finalized, f + o <= blocks and o <= openBlocks:
    // f g + o a is at most blocks g + openBlocks max(0, a - g) (an accumulator a outweighs a
    // block's grids g unless the direction tensors are kept).
    const double g = FiberVolume::gridBytesPerBlock(albedo, tensors), a = FiberVolume::accumulatorBytesPerBlock(albedo);
    e.mediumBytes = e.blocks * g + e.openBlocks * std::max(0.0, a - g);
  }
  return e;
}

std::vector<std::string> fitMemoryBudget(Scene& sc, bool curves, bool variance) {
  std::vector<std::string> notes;
  const std::string file = sc.file.string();
  const FiberObject& obj = sc.object;
  // The film and its variance (12-byte pixels), the EXR's and PNG's write buffers.
  const double pixels = double(sc.camera.width) * double(sc.camera.height);
  const double filmBytes = pixels * (12.0 * (variance ? 2 : 1) + 16.0 + 4.0);
  checkMemory(file, "/camera/resolution", filmBytes, "a film of " + std::to_string(sc.camera.width) + " x " + std::to_string(sc.camera.height) + " pixels");
  const std::string sizeKey = obj.pointer + (obj.kind == FiberObject::Kind::StraightYarn ? "/length_mm" : "/stitches");
  if (curves) {
    const BuildEstimate e = estimateBuild(sc, 0);
    char what[160];
    std::snprintf(what, sizeof what, "the explicit curves of %.3g fiber vertices (%.0f mm of yarn) with the film", e.fiberVertices, e.yarnLengthMm);
    checkMemory(file, sizeKey, filmBytes + e.batchBytes + e.curvesBytes, what);
    return notes;
  }
  const double asked = objectVoxelSize(sc);
  BuildEstimate e = estimateBuild(sc, asked);
  auto total = [&](const BuildEstimate& x) { return filmBytes + x.batchBytes + x.mediumBytes; };
  auto describe = [&](const BuildEstimate& x) {
    char what[200];
    std::snprintf(what, sizeof what, "the medium at %.4g mm voxels (%.3g blocks of %d^3 voxels for %.0f mm of yarn) with the film",
                  x.voxelSizeMm, x.blocks, FiberVolume::blockSide(), x.yarnLengthMm);
    return std::string(what);
  };
  if (total(e) <= double(memoryBudget())) return notes;
  if (obj.voxelSizeMm > 0) checkMemory(file, obj.pointer + "/voxel_size_mm", total(e), describe(e));
  // "auto": the level of detail coarsens the voxels (by steps of 2^(1/4)) until the medium
  // fits, up to the 1 mm that "auto" allows.
  double v = asked;
  while (total(e) > double(memoryBudget()) && v < 1.0) {
    v = std::min(1.0, v * std::pow(2.0, 0.25));
    e = estimateBuild(sc, v);
  }
  checkMemory(file, obj.pointer + "/voxel_size_mm", total(e), describe(e) + " even at the coarsest automatic voxel size");
  sc.object.voxelSizeMm = v;
  char note[240];
  std::snprintf(note, sizeof note,
                "voxel size coarsened from %.4g mm (the pixel footprint) to %.4g mm to keep the medium (about %s) inside the memory budget of %s",
                asked, v, formatBytes(total(e)).c_str(), formatBytes(double(memoryBudget())).c_str());
  notes.push_back(note);
  return notes;
}

}  // namespace knit
