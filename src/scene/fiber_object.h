// The forward path from a scene's fiber object to a voxel medium. For a knit patch: pattern
// -> loop centerlines -> straight yarn fibers with flyaways (Ch. 5.4) -> fibers deformed
// along each row (after the yarn contacts are relaxed, where the scene asks) -> voxel grids; for a straight yarn, the fibers laid along x.
#pragma once

#include <string>
#include <vector>

#include "core/progress.h"
#include "render/fiber_curves.h"
#include "scene/scene.h"
#include "stitch/relax.h"
#include "volume/fiber_volume.h"

namespace knit {

struct BuildStats {
  int rows = 0, cols = 0;      ///< stitches (1 x 1 for a straight yarn)
  int rowsCulled = 0;          ///< patch rows with no stitch in the camera's view, not generated
  size_t fibers = 0, flyaways = 0, fiberVertices = 0;
  double yarnLengthMm = 0;     ///< total centerline length
  double fiberVolumeMm3 = 0;   ///< volume of all fibers (length x cross-section)
  double voxelSizeMm = 0;
  double secondsYarn = 0, secondsDeform = 0, secondsVoxelize = 0;
  bool relaxed = false;        ///< yarn contacts were relaxed (scene key "relax")
  RelaxStats relax;            ///< of the relaxed rows: contacts before and after, length change, time
};

/// The voxel size the object is modeled at: the scene's value, or for "auto" the camera's
/// pixel footprint at the object's centre (one voxel per pixel), clamped to [0.005, 1] mm.
double objectVoxelSize(const Scene& scene);

/// What building the object will cost, estimated before any of it is built (core/budget.h):
/// a sample of the yarn laid along the object's first visible row (or the straight yarn)
/// gives the fiber vertices and touched voxel blocks per mm, scaled by the yarn length of the
/// rows that are built. voxelSizeMm 0: no medium (explicit curves).
struct BuildEstimate {
  double voxelSizeMm = 0;
  double yarnLengthMm = 0;     ///< centerline length of the rows built
  double longestBatchMm = 0;   ///< the longest row (the fibers held at once by the medium's build)
  double fiberVertices = 0;    ///< of the whole object
  double blocks = 0;           ///< accumulation blocks the fibers touch
  double openBlocks = 0;       ///< of them, the most whose accumulators are held at once
  double batchBytes = 0;       ///< one row's fibers, straight and deformed
  double mediumBytes = 0;      ///< the voxel build's peak: every block's grids, the open blocks' accumulators
  double curvesBytes = 0;      ///< explicit curves: buffers and Embree's BVH
};
/// Bytes per fiber vertex of the explicit curves (FiberCurves' 16-byte vertices, index and
/// colour per segment, and Embree's BVH): the default scene's build grows the process by
/// 76 bytes per vertex (bench/budget-estimate.sh).
constexpr double kCurveBytesPerVertex = 80;
BuildEstimate estimateBuild(const Scene& scene, double voxelSizeMm);

/// Keeps the scene inside the memory budget before anything is built: refuses a film, an
/// explicit voxel size or a set of curves that would pass it (knit::InputError naming the key
/// and the estimate); a voxel size of "auto" is coarsened until the medium fits (the returned
/// notes say so), and refused only where even 1 mm voxels would not.
std::vector<std::string> fitMemoryBudget(Scene& scene, bool curves, bool variance);

/// Builds and finalizes the object's voxel medium. A patch is built one row at a time, each
/// row from its own seed derived from the yarn seed, so the fibers held are one row's; after
/// each row the voxel blocks that no later row reaches are finalized, so the accumulators
/// held are those of the few rows whose fibers meet (FiberVolume::finalizeUnreached);
/// rows none of whose stitches (widened by one stitch, for the shadows they cast) is in the
/// camera's view are not generated, and fibers outside the box around the visible stitches
/// (widened likewise, and 2 mm more for flyaways) are not voxelized.
FiberVolume buildFiberVolume(const Scene& scene, const ProgressFn& progress = {}, BuildStats* stats = nullptr);

/// The same fibers (same seeds, rows and clipping) as explicit curves, the reference
/// representation (render/fiber_curves.h); stats' voxel fields stay 0.
FiberCurves buildFiberCurves(const Scene& scene, const ProgressFn& progress = {}, BuildStats* stats = nullptr);

}  // namespace knit
