// The scene description that knitrender reads (docs/scene-format.md documents every key).
// Geometry in millimeters, angles in degrees where the key says _deg.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "render/render_spec.h"
#include "stitch/irregularity.h"
#include "stitch/loops.h"
#include "stitch/pattern.h"
#include "yarn/yarn_params.h"

namespace knit {

/// The scene's fiber object: a knit patch, or a straight yarn across the frame (the yarn
/// photographs of Fig. 5.10). Both are voxelized into one medium.
struct FiberObject {
  enum class Kind { KnitPatch, StraightYarn } kind = Kind::KnitPatch;
  std::string pointer = "/objects/0";  ///< its JSON pointer in the scene file, for errors
  // knit_patch
  Pattern repeat;            ///< the pattern's repeat, tiled to `cols` x `rows`
  std::string patternName;   ///< name, "chart" or the pattern file path, for reports
  int cols = 12, rows = 12;  ///< size in stitches
  double stitchWidthMm = 4.0, stitchHeightMm = 3.2;
  Irregularity irregularity;  ///< hand-knit unevenness (none by default)
  bool relax = false;         ///< relax yarn contacts (stitch/relax.h) before the fibers are laid
  double relaxContactRadiusMm = 0;  ///< yarns touch at twice this; 0: the yarn's envelope radius
  /// Colour stripes, from the bottom row up and repeated: rows of each colour (its albedo).
  /// Empty: every row has `albedo`.
  struct Stripe {
    int rows = 1;
    Rgb albedo = Rgb::Constant(0.8f);
  };
  std::vector<Stripe> stripes;
  /// The albedo of row `row`'s yarn.
  Rgb rowAlbedo(int row) const;
  // straight_yarn: along x, centred on the origin
  double lengthMm = 24;
  // both
  YarnParams yarn;
  Rgb albedo{0.8f, 0.8f, 0.8f};   ///< single-scattering albedo of the fibers
  double roughness = 0.25;        ///< width of the fiber flakes' lobe (Jakob et al. 2010; SGGX's g)
  PhaseKind phaseFunction = PhaseKind::FiberMicroflake;
  /// Extinction independent of direction (k rho times the mean projected area), as media
  /// without microflake extinction model it.
  bool isotropicExtinction = false;
  double voxelSizeMm = 0;         ///< 0 = auto (from the camera's pixel footprint)
  double densityScale = 1;        ///< multiplies the physical extinction

  /// knit_patch: the material's neural BTF as its far level of detail (scene/btf_surface.h).
  struct BtfLod {
    std::filesystem::path model;  ///< the model folder (empty: none, the patch is always a volume)
    enum class Mode { Auto, Volume, Surface } mode = Mode::Auto;
    double switchTexels = 1;      ///< auto: the surface where a pixel covers at least this many BTF texels
  } btf;

  Pattern pattern() const { return repeat.tiled(rows, cols); }
  /// The in-plane displacement of the hand-knit irregularity (identity when there is none).
  PatchWarp warp() const { return PatchWarp(irregularity, rows, cols, stitchWidthMm, stitchHeightMm); }
  LoopShape loopShape() const { return loopShapeFor(stitchWidthMm, stitchHeightMm, yarn.yarnRadius()); }
  /// Centre of the object (mm): the patch's middle, or the origin for a straight yarn.
  Eigen::Vector3d centre() const;
  /// The fibers as the renderer's material, with the extinction scale of its yarn's fibers.
  FiberMaterial material() const;
};

/// A btf_surface object: a patch of a knit material drawn as the textured surface of its neural
/// BTF (scene/btf_surface.h), on the plane z = 0 beside the scene's fiber object.
struct BtfSurfaceSpec {
  std::string pointer;          ///< its JSON pointer in the scene file, for errors
  std::filesystem::path model;  ///< the model folder (training/latent: model_k*/)
  Eigen::Vector2d originMm{0, 0};  ///< its lower left corner, where a tile starts
  int cols = 12, rows = 12;     ///< size in stitches (of the BTF's tile)
};

struct Scene {
  std::filesystem::path file;
  std::vector<std::filesystem::path> files;  ///< the yarn and pattern files the scene names (read)
  CameraSpec camera;
  std::vector<LightSpec> lights;
  FilmSpec film;
  IntegratorSpec integrator;
  FiberObject object;
  std::vector<BtfSurfaceSpec> surfaces;
  GroundSpec ground;
  uint64_t hash = 0;   ///< FNV-1a hash of the scene file's canonical JSON
  std::vector<std::string> warnings;  ///< e.g. yarn parameters outside Table 5.B.1

  /// What the renderer is given besides geometry: camera, lights, film, integrator, ground
  /// and the fiber object's material.
  RenderSpec renderSpec() const;
};

/// Extinction per unit volume fraction and unit projected area (1/mm) of fibers of the
/// given cross-section: a fiber of radius r at volume fraction rho blocks 2 rho / (pi r) per
/// mm across its axis, which the microflake's projected area sigma = 1/pi reproduces with
/// this factor 2 / r (r = sqrt(t_x t_y)).
float fiberExtinctionScale(const YarnParams& yarn, double densityScale);

/// Reads and validates a scene file. Throws knit::InputError naming the file, the JSON
/// pointer of the offending value and what was expected.
Scene loadScene(const std::filesystem::path& file);

/// The key tables of docs/scene-format.md, generated from the tables parseScene reads by
/// (scene/scene_keys.h): (name, Markdown table) for the camera, film, integrator, each light
/// type, each object type and the objects inside a knit_patch.
std::vector<std::pair<std::string, std::string>> sceneFormatTables();

/// Reads a scene from JSON text; `file` is used for messages and relative paths.
Scene parseScene(const std::string& text, const std::filesystem::path& file);

}  // namespace knit
