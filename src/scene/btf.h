// BTF capture of a knit material by the renderer. A material is a scene's knit_patch (its
// pattern, yarn, optics and ground); its bidirectional texture function is measured the way
// the Bonn dome measured UBO2014's real samples (Weinmann et al. 2014; thesis Sec. 2.1): one
// pattern repeat, seen in parallel projection from each view direction under a distant light
// from each light direction. The repeat is cut from the middle of a patch wide enough that
// every ray into it meets the neighbours that shadow and mask it, the medium is built once,
// and each view's paths are lit by every light direction at once (renderBtfView).
//
// The value stored is L_o / E: the radiance leaving the reference plane z = 0 toward the view
// per unit irradiance on a plane normal to the light, so the cosine of the light's
// inclination is in it (a white Lambertian plane gives cos(theta_i) / pi), as in a measured
// BTF. Layout: value[view][light][row][column][rgb], row 0 at the tile's top (largest y).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/progress.h"
#include "render/integrator.h"
#include "scene/scene.h"
#include "volume/fiber_volume.h"

namespace knit {

/// The 151 directions of the Bonn dome of UBO2014: rings at inclinations 0, 11, 23.5, 30,
/// 37.5, 45, 52.5, 60, 67.5 and 75 degrees holding 1, 6, 12, 12, 12, 18, 18, 24, 24 and 24
/// azimuths, evenly spaced from offsets of 0, 15, 0, 15, 0, 0, 7.5, 0, 7.5 and 0 degrees (the
/// sampling of the University of Bonn's btflib, create_ubo_dome1_sampling). Unit vectors,
/// (sin t cos p, sin t sin p, cos t), in ring order.
std::vector<Eigen::Vector3d> ubo2014Directions();

/// n directions of a spherical Fibonacci lattice on the cap of inclinations up to maxThetaDeg
/// (each the centre of an equal-area cell: z = 1 - (i + 1/2) (1 - cos maxTheta) / n, azimuth
/// 2 pi i / golden ratio), for captures coarser than the dome's.
std::vector<Eigen::Vector3d> fibonacciDirections(int n, double maxThetaDeg);

/// A capture specification (docs/btf-format.md).
struct BtfSpec {
  std::filesystem::path file;
  std::filesystem::path scenePath;           ///< the material's scene
  Scene scene;                               ///< its camera and lights are replaced for the capture
  std::string directionSet = "ubo2014";      ///< "ubo2014" or "fibonacci"
  double maxThetaDeg = 75;                   ///< fibonacci: the cap's inclination
  std::vector<Eigen::Vector3d> directions;   ///< used for the lights and the views alike
  int texels = 24;                           ///< texels along the tile's longer side
  int spp = 16;                              ///< paths per texel and view (each lit by every light)
  uint64_t seed = 1;
  double marginMm = 0;                       ///< patch around the tile; 0 = auto (btfLayout)
  uint64_t hash = 0;                         ///< btfSpecHash: what the values depend on
  std::vector<std::filesystem::path> files;  ///< every file read: the scene and what it reads
};

/// A hash of the material scene's canonical JSON and every setting the values depend on
/// (recomputed by a caller that overrides spp or seed).
uint64_t btfSpecHash(const BtfSpec& spec);

/// Reads and validates a capture specification; the scene it names is read relative to it.
/// Throws knit::InputError naming the file and the JSON pointer.
BtfSpec loadBtfSpec(const std::filesystem::path& file);

/// Where the texels lie and the patch they are cut from.
struct BtfLayout {
  int tileCols = 1, tileRows = 1;   ///< stitches of the tile: the pattern repeat (rows: with the stripes' period)
  int nx = 1, ny = 1;               ///< texels across and up the tile
  double texelX = 0, texelY = 0;    ///< texel size (mm); the tile is nx texelX by ny texelY
  Eigen::Vector2d origin{0, 0};     ///< the tile's lower left corner (mm)
  int repeatsX = 0, repeatsY = 0;   ///< tiles of patch on each side of the captured one
  double marginMm = 0;              ///< the patch's reach beyond the tile it must have
  double zTop = 0, zLow = 0;        ///< the yarn envelope's top and the lowest surface (ground or yarn)
};

/// The layout of a capture. The auto margin is the horizontal reach of a ray at the largest
/// inclination theta of the directions that enters the fabric's top over the tile, goes down
/// to the lowest surface and returns up to the top toward a light at theta:
/// (2 |z_low| + z_top) tan(theta).
BtfLayout btfLayout(const BtfSpec& spec);

/// The scene rendered: the material's patch tiled to 2 repeats + 1 tiles a side, a camera
/// over all of it (so that no row is culled), one sun of irradiance 1 per direction, the
/// spec's spp and seed, and voxels of the material's size ("auto": the texel's).
Scene btfScene(const BtfSpec& spec, const BtfLayout& layout);

/// The view of direction index v.
BtfView btfView(const BtfSpec& spec, const BtfLayout& layout, int v);

/// A captured BTF and the variance of each of its means, both [view][light][row][column][rgb].
struct Btf {
  int views = 0, lights = 0, nx = 0, ny = 0;
  std::vector<float> values, variance;
  size_t index(int view, int light, int row, int col) const {
    return (((size_t(view) * lights + light) * ny + row) * nx + col) * 3;
  }
};

struct BtfCaptureOptions {
  int threads = 0;
  ProgressFn progress;                 ///< stage "btf" ("btf (N views resumed)"): the fraction of this run's views done
  std::filesystem::path partsDir;      ///< finished views are kept here; a rerun resumes from them
};

struct BtfCaptureStats {
  double seconds = 0;     ///< of the views rendered by this run
  int viewsResumed = 0;   ///< read back from partsDir
  uint64_t paths = 0, nonFinite = 0;
};

/// Renders every view of the spec's directions with the medium of btfScene, each view saved
/// to partsDir (atomically) as soon as it is done; views already there from a run of the same
/// spec (its hash) are read back instead of rendered, so an interrupted capture resumes where
/// it stopped and gives the same values. Views saved by another spec make it refuse
/// (knit::InputError naming partsDir). Throws knit::Cancelled when progress asks to stop.
Btf captureBtf(const BtfSpec& spec, const BtfLayout& layout, const Scene& scene, const FiberVolume& volume,
               const BtfCaptureOptions& options, BtfCaptureStats* stats = nullptr);

/// Bytes a capture holds in memory at its end (values and variance).
double btfBytes(const BtfSpec& spec, const BtfLayout& layout);

/// NumPy .npy (version 1.0, little-endian float32, C order), shape (views, lights, rows,
/// columns, 3): the values, or with `variance` the variance of each.
void writeBtfNpy(const std::filesystem::path& file, const Btf& btf, bool variance = false);
/// A float EXR atlas: the tile of (view v, light l) at tile column l, tile row v, with `meta`
/// as string attributes.
void writeBtfExr(const std::filesystem::path& file, const Btf& btf, const std::map<std::string, std::string>& meta);
/// A contact sheet for the eye: up to 10 x 10 tiles, views down and lights across, picked
/// evenly from the direction list (for ubo2014: the first direction of each ring).
void writeBtfPreview(const std::filesystem::path& file, const Btf& btf, const BtfSpec& spec);
/// The sidecar JSON that says what the arrays hold: layout, directions, texel size, the
/// material, the sampling, the time and the mean noise.
std::string btfDescription(const BtfSpec& spec, const BtfLayout& layout, const Scene& scene, const Btf& btf,
                           const BtfCaptureStats& stats, double voxelSizeMm);

}  // namespace knit
