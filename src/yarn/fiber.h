// Fibers: polylines with an elliptical cross-section, the common currency of the yarn model,
// the stitch deformation and the voxelizer. Units: millimeters.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace knit {

/// One fiber: a polyline (mm) and the radii of its elliptical cross-section (t_x, t_y of
/// Table 5.1, mm).
struct Fiber {
  std::vector<Eigen::Vector3f> points;
  float radiusX = 0.01f;
  float radiusY = 0.01f;

  /// Cross-section area pi * t_x * t_y (mm^2).
  double crossSectionArea() const { return M_PI * double(radiusX) * double(radiusY); }
  /// Polyline length (mm).
  double length() const;
  /// Fiber volume: length times cross-section area (mm^3).
  double volume() const { return length() * crossSectionArea(); }
};

using FiberSet = std::vector<Fiber>;

/// Total volume of a set of fibers (mm^3).
double totalVolume(const FiberSet& fibers);

}  // namespace knit
