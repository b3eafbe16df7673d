// Volumetric path tracing of the voxelized fiber medium (with an optional diffuse ground):
// null-collision delta tracking over a coarse majorant grid walked by a 3D DDA, next-event
// estimation with multiple importance sampling and ratio-tracked shadow rays, Russian roulette.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "core/progress.h"
#include "render/render_spec.h"
#include "volume/fiber_volume.h"

namespace knit {

/// A linear-light RGB image, row-major, row 0 at the top.
struct Film {
  int width = 0, height = 0;
  std::vector<Rgb> pixels;
  Rgb& at(int x, int y) { return pixels[size_t(y) * width + x]; }
  const Rgb& at(int x, int y) const { return pixels[size_t(y) * width + x]; }
};

struct RenderOptions {
  int threads = 0;          ///< 0 = all hardware threads
  int spp = 0;              ///< 0 = the scene's integrator.spp
  /// Side of a majorant-grid cell, in voxels; 0: majorantBlock's choice (docs/PERFORMANCE.md,
  /// "Tracking cost").
  int blockVoxels = 0;
  ProgressFn progress;      ///< called from the calling thread only
  Film* variance = nullptr; ///< if set: per pixel and channel, the variance of the pixel's mean
  /// Russian roulette on light samples of small contribution before their shadow rays, with a
  /// reference radiance from a pilot (renderScene without BTF surfaces; docs/PERFORMANCE.md,
  /// "Tracking cost"). Unbiased either way.
  bool shadowRoulette = true;
};

/// The majorant cells' side for this medium: `requested` where it is positive, else the finest
/// of 2, 4 and 8 voxels whose grid (dense over the active voxels' bounding box, 4 bytes a cell)
/// takes at most an eighth of the medium's own memory. Cells of 2 are the most efficient on
/// both scenes measured, but their grid grows with the bounding box, not the voxels: 301 MiB for
/// the close-up's 2 GiB medium, whose cells of 4 take 38 MiB.
int majorantBlock(const FiberVolume& volume, int requested);

struct RenderStats {
  double seconds = 0;
  uint64_t paths = 0;
  uint64_t scatterEvents = 0;
  uint64_t nonFinite = 0;  ///< samples left out of their mean for a non-finite value
  /// The medium's tentative collisions (delta and ratio tracking), each a grid lookup, and the
  /// mean over them of sigma_t / majorant: the share that is real. What a tighter majorant
  /// raises (renderScene only).
  uint64_t mediumLookups = 0;
  double realCollisionShare = 0;
  /// The majorant cells the DDA stepped through, empty ones included (renderScene only).
  uint64_t majorantSteps = 0;
  /// The shadow-ray roulette's reference radiance (0: off).
  float shadowReference = 0;
};

/// The fibers' projected area averaged over all directions, under the material's phase
/// function (what `extinction: isotropic` multiplies k rho by).
float meanProjectedArea(const FiberMaterial& material);

class FiberCurves;

/// One view of a BTF capture (scene/btf.h): parallel rays along -direction through the
/// texels of a rectangle of the reference plane z = 0, each path lit by every sun of the
/// scene at once.
struct BtfView {
  Eigen::Vector3d direction{0, 0, 1};  ///< unit, toward the viewer (z > 0)
  Eigen::Vector2d origin{0, 0};        ///< the rectangle's lower left corner (mm)
  double texelX = 0.1, texelY = 0.1;   ///< texel size (mm)
  int nx = 1, ny = 1;                  ///< texels; row 0 at the top (largest y), as in a Film
  double zStart = 10;                  ///< rays start where they cross this height (or the medium's top, if higher)
  uint64_t stream = 0;                 ///< texel t (row-major) draws from random stream `stream + t`
};

/// Radiance leaving each texel of the view toward the viewer under each of the scene's lights
/// (which must all be suns), as [light][row][column]; a sun of irradiance 1 gives the BTF
/// value L_o / E. Every path scatters once for all lights: its next-event estimate is kept
/// per sun. Samples with a non-finite value for any light are left out of the mean (and
/// counted in stats->nonFinite). `variance`, if set, receives the variance of each mean.
std::vector<Rgb> renderBtfView(const RenderSpec& spec, const FiberVolume& volume, const BtfView& view, const RenderOptions& options,
                               std::vector<Rgb>* variance = nullptr, RenderStats* stats = nullptr);

/// A query of a BTF surface: the texel hit (row-major from the tile's top row) and the unit
/// directions toward the light and the viewer.
struct BtfQuery {
  int texel = 0;
  Eigen::Vector3f light, view;
};

/// A knit patch drawn as a surface instead of a volume (scene/btf_surface.h): the rectangle
/// [lo, hi] of the reference plane z = 0, facing +z, covered by the tiles of a BTF whose texel
/// (0, 0) lies at the top left of the tile with lower left corner `tileOrigin`. `evaluate`
/// gives the BTF value L_o / E (cosine included, docs/btf-format.md) of each query, many at
/// once, and may be called from several threads. The BTF holds the material's self-shadowing,
/// masking and interreflection, so a path that meets the surface ends there: its radiance is
/// the BTF times the light arriving from each light (next-event estimation alone). The surface
/// is opaque to every other ray and shadow ray; its underside is black.
struct BtfSurface {
  Eigen::Vector2d lo{0, 0}, hi{0, 0};
  Eigen::Vector2d tileOrigin{0, 0};
  int nx = 1, ny = 1;
  double texelX = 1, texelY = 1;  ///< mm
  std::function<void(const std::vector<BtfQuery>&, std::vector<Rgb>&)> evaluate;
  /// The texel under the point (x, y) of the plane, the tiles repeated in both directions.
  int texelAt(double x, double y) const;
};

/// Renders BTF surfaces (with the spec's ground and lights) and no medium: a knit patch drawn
/// as its surface, or a scene's btf_surface objects. The surfaces' queries are decoded in
/// batches of a pixel tile's samples.
Film renderSurfaces(const RenderSpec& spec, const std::vector<const BtfSurface*>& surfaces, const RenderOptions& options,
                    RenderStats* stats = nullptr);

/// Renders the fiber medium of the voxel grids, with the BTF surfaces beside it. The image
/// depends only on the spec, the grids, the seed and spp, never on the thread count. A sample with a non-finite value is left
/// out of its pixel's mean, which is taken over the finite samples alone, and counted in
/// stats->nonFinite (as in renderSurfaces and renderCurves). Throws knit::Cancelled if the
/// progress callback returns false.
Film renderScene(const RenderSpec& spec, const FiberVolume& volume, const RenderOptions& options,
                 RenderStats* stats = nullptr, const std::vector<const BtfSurface*>& surfaces = {});

/// Renders the fibers as explicit curves (fiber_curves.h) instead of the voxel medium: the
/// reference representation. Fiber hits scatter by the rough specular reflector of
/// fiber_bsdf.h with the material's roughness as the flakes' gamma and its albedo; shadow
/// rays are blocked by any fiber. Lights, ground, camera and sampling are the medium's.
Film renderCurves(const RenderSpec& spec, const FiberCurves& curves, const RenderOptions& options,
                  RenderStats* stats = nullptr);

}  // namespace knit
