// A yarn centerline with arc length and rotation-minimizing frames, and the deformation of
// straight-yarn fibers along it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "yarn/fiber.h"

namespace knit {

/// A polyline centerline parameterized by arc length (mm), with rotation-minimizing frames
/// computed by the double reflection method (Wang et al. 2008, "Computation of rotation
/// minimizing frames").
class Centerline {
 public:
  explicit Centerline(std::vector<Eigen::Vector3d> points);

  double length() const { return arc_.back(); }
  const std::vector<Eigen::Vector3d>& points() const { return pts_; }

  /// Position, tangent and the two normals (N, B) at arc length s, interpolated linearly
  /// between samples (the frame re-orthonormalized).
  void frame(double s, Eigen::Vector3d& pos, Eigen::Vector3d& T, Eigen::Vector3d& N,
             Eigen::Vector3d& B) const;

 private:
  std::vector<Eigen::Vector3d> pts_, tan_, nrm_;
  std::vector<double> arc_;
};

/// Maps fibers of a straight yarn along +z onto the centerline: a point (x, y, z) goes to
/// C(z) + x N(z) + y B(z), with z taken as arc length, so each fiber keeps its distance and
/// angle in the cross-section.
FiberSet deformAlong(const FiberSet& straight, const Centerline& centerline);

}  // namespace knit
