// What the renderer is given besides its geometry (the voxel medium, the explicit curves or the
// BTF surfaces): camera, lights, film, integrator settings, the ground and the fibers' material.
// The scene module (src/scene) reads these from a scene file; the renderer knows nothing of
// scene files, yarns or stitches. Geometry in millimeters.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace knit {

using Rgb = Eigen::Array3f;

struct CameraSpec {
  Eigen::Vector3d position{0, 0, 100}, target{0, 0, 0}, up{0, 1, 0};
  double fovDeg = 40;  ///< vertical field of view
  int width = 512, height = 512;
};

struct LightSpec {
  enum class Type { Sun, Environment, Sphere } type = Type::Sun;
  Eigen::Vector3d direction{0, 0, 1};  ///< sun: unit vector toward the sun
  Eigen::Vector3d position{0, 0, 0};   ///< sphere: centre (mm)
  double radius = 1;                   ///< sphere: radius (mm)
  Rgb color{1, 1, 1};                  ///< sun: irradiance; environment, sphere: radiance
};

struct IntegratorSpec {
  int spp = 32;
  int maxDepth = 64;       ///< scattering events per path
  int rrDepth = 4;         ///< Russian roulette starts after this many events
  uint64_t seed = 1;
};

struct FilmSpec {
  double exposureEv = 0;   ///< exposure of the tone-mapped PNG, in stops
};

struct GroundSpec {
  bool enabled = false;
  double heightMm = -3;   ///< the plane z = heightMm (the patch's right side faces +z)
  Rgb albedo{0.5f, 0.5f, 0.5f};
};

/// The fibers' phase function (render/phase/phase.h has each kind's paper and equations).
enum class PhaseKind { FiberMicroflake, Sggx, SggxDiffuse, Isotropic };

/// The fibers as a scattering material: extinction sigma_t(x, w) = k rho(x) sigma(w) from the
/// voxels' volume fraction rho and the phase function's projected area sigma.
struct FiberMaterial {
  Rgb albedo{0.8f, 0.8f, 0.8f};  ///< single-scattering albedo (where the voxels carry none)
  double roughness = 0.25;       ///< width of the flakes' lobe (Jakob et al. 2010's gamma; SGGX's g)
  PhaseKind phase = PhaseKind::FiberMicroflake;
  /// Extinction independent of direction (k rho times the mean projected area).
  bool isotropicExtinction = false;
  /// k: extinction per unit volume fraction and unit projected area (1/mm).
  float extinctionScale = 1;
};

struct RenderSpec {
  CameraSpec camera;
  std::vector<LightSpec> lights;
  FilmSpec film;
  IntegratorSpec integrator;
  GroundSpec ground;
  FiberMaterial fibers;
};

}  // namespace knit
