#include "render/knit_patch.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/random.h"
#include "stitch/centerline.h"
#include "stitch/loops.h"
#include "yarn/generator.h"

namespace knit {
namespace {
double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

double patchVoxelSize(const Scene& sc) {
  if (sc.patch.voxelSizeMm > 0) return sc.patch.voxelSizeMm;
  Eigen::Vector3d centre(0.5 * sc.patch.cols * sc.patch.stitchWidthMm, 0.5 * sc.patch.rows * sc.patch.stitchHeightMm, 0);
  double dist = (centre - sc.camera.position).norm();
  double footprint = 2 * dist * std::tan(sc.camera.fovDeg * M_PI / 360.0) / sc.camera.height;
  return std::clamp(footprint, 0.02, 1.0);
}

FiberVolume buildPatchVolume(const Scene& sc, const ProgressFn& progress, PatchStats* stats) {
  const PatchSpec& ps = sc.patch;
  const Pattern pattern = ps.pattern();
  const LoopShape shape = ps.loopShape();
  PatchStats st;
  st.rows = pattern.rows;
  st.cols = pattern.cols;
  st.voxelSizeMm = patchVoxelSize(sc);
  FiberVolume volume(st.voxelSizeMm);
  for (int row = 0; row < pattern.rows; ++row) {
    if (progress && !progress("build", double(row) / pattern.rows)) throw Cancelled{};
    Centerline centerline(rowCenterline(pattern, shape, row));
    auto t0 = std::chrono::steady_clock::now();
    FiberSet straight = generateYarn(ps.yarn, centerline.length(), deriveSeed(ps.yarn.seed, uint64_t(row)));
    st.secondsYarn += since(t0);
    t0 = std::chrono::steady_clock::now();
    FiberSet fibers = deformAlong(straight, centerline);
    st.secondsDeform += since(t0);
    t0 = std::chrono::steady_clock::now();
    volume.addFibers(fibers);
    st.secondsVoxelize += since(t0);
    st.yarnLengthMm += centerline.length();
    st.fibers += fibers.size();
    for (const auto& f : fibers) st.fiberVertices += f.points.size();
    st.fiberVolumeMm3 += totalVolume(fibers);
  }
  auto t0 = std::chrono::steady_clock::now();
  volume.finalize();
  st.secondsVoxelize += since(t0);
  if (progress) progress("build", 1.0);
  if (stats) *stats = st;
  return volume;
}

}  // namespace knit
