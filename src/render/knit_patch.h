// The forward path from a scene's knit patch to a voxel medium: pattern -> loop centerlines
// -> straight yarn fibers (Ch. 5.4) -> fibers deformed along each row -> voxel grids.
#pragma once

#include "core/progress.h"
#include "render/scene.h"
#include "volume/fiber_volume.h"

namespace knit {

struct PatchStats {
  int rows = 0, cols = 0;
  size_t fibers = 0, fiberVertices = 0;
  double yarnLengthMm = 0;     ///< total centerline length
  double fiberVolumeMm3 = 0;   ///< volume of all fibers (length x cross-section)
  double voxelSizeMm = 0;
  double secondsYarn = 0, secondsDeform = 0, secondsVoxelize = 0;
};

/// The voxel size the patch is modeled at: the scene's value, or for "auto" the camera's
/// pixel footprint at the patch centre (one voxel per pixel), clamped to [0.02, 1] mm.
double patchVoxelSize(const Scene& scene);

/// Builds and finalizes the patch's voxel medium. Rows are generated one at a time, each
/// from its own seed derived from the yarn seed, so memory stays bounded by one row.
FiberVolume buildPatchVolume(const Scene& scene, const ProgressFn& progress = {}, PatchStats* stats = nullptr);

}  // namespace knit
