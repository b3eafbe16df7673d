// Fibers as explicit curves: the reference representation of the patch, against which the
// voxel medium is measured. Every fiber segment is an Embree round linear curve (a cone
// between two spheres) of the fiber's radius sqrt(t_x t_y), the radius whose cross-section
// area the voxels' volume fraction uses. Embree stays inside fiber_curves.cpp.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "yarn/fiber.h"

namespace knit {

class FiberCurves {
 public:
  FiberCurves();
  ~FiberCurves();
  FiberCurves(FiberCurves&&) noexcept;
  FiberCurves& operator=(FiberCurves&&) noexcept;

  /// Adds the fibers' segments whose midpoint lies in [lo, hi] (mm).
  void addFibers(const FiberSet& fibers, const Eigen::Vector3f& lo = Eigen::Vector3f::Constant(-1e30f),
                 const Eigen::Vector3f& hi = Eigen::Vector3f::Constant(1e30f));
  /// As above, for fibers of the given albedo, which hits on them report. All fibers come
  /// with an albedo or none does.
  void addFibers(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f& albedo);
  /// Builds the BVH; call once, after the last addFibers and before any query.
  void commit();

  size_t segments() const;
  size_t memoryBytes() const;  ///< vertex and index buffers handed to Embree

  struct Hit {
    float t = 0;
    Eigen::Vector3f normal;   ///< unit surface normal, facing the ray's origin
    Eigen::Vector3f tangent;  ///< unit fiber direction at the hit
    bool hasAlbedo = false;   ///< the fiber was added with an albedo
    Eigen::Vector3f albedo{0, 0, 0};
  };
  /// Nearest fiber surface along o + t d with t in (tMin, tMax); d of unit length.
  bool intersect(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tMin, float tMax, Hit& hit) const;
  /// Any fiber along o + t d with t in (tMin, tMax).
  bool occluded(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tMin, float tMax) const;

 private:
  void addSegments(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace knit
