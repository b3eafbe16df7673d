// Yarn centerlines through knit and purl loops, row by row, each loop pulled through the loop
// of the row below. Units: millimeters. The patch lies in the xy plane (x along a row, y up
// the wales), its right side facing +z.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "stitch/pattern.h"

namespace knit {

/// Shape of the loops. Loop shape per stitch, local parameter tau in [-pi, pi) with the loop
/// head at tau = 0 and the sinkers (the yarn between neighbouring loops) at tau = +-pi:
///   x = w (i + 1/2 + (tau + a sin 2 tau) / 2 pi)      (the a-term forms the head's bulb)
///   y = h (j + 1/2) + b cos tau
///   z = d (sin^2(tau) s_leg - cos^2(tau) s_part),  s_part = s_head (|tau| < pi/2) or s_sinker
/// with s = +1 for knit, -1 for purl: the legs take the sign of their own stitch (in front for
/// knit), the head that of the stitch above (which is pulled through this head), the sinker
/// the mean of its two neighbours. For stockinette this is z = -d cos(2 tau). So purl is knit seen from the back,
/// and reverse stockinette is stockinette mirrored in depth.
struct LoopShape {
  double stitchWidth = 4.0;   ///< w: wale spacing (mm)
  double stitchHeight = 3.2;  ///< h: course spacing (mm)
  double bulb = 1.2;          ///< a: head bulb (dimensionless)
  double loopHeight = 0.75;   ///< b / h: half loop height as a fraction of h
  double depth = 1.15;        ///< d: loop depth (mm); about 1.7 yarn radii
  int samplesPerStitch = 96;  ///< polyline samples per stitch
};

/// Position on the centerline of row `row` at stitch coordinate t in [0, cols] (stitch i
/// spans [i, i+1)).
Eigen::Vector3d loopPoint(const Pattern& pattern, const LoopShape& shape, int row, double t);

/// Centerline polyline of one row: samplesPerStitch points per stitch, first and last at
/// the patch edges.
std::vector<Eigen::Vector3d> rowCenterline(const Pattern& pattern, const LoopShape& shape, int row);

/// A loop shape scaled to a yarn of the given radius (mm): depth about 1.7 radii.
LoopShape loopShapeFor(double stitchWidth, double stitchHeight, double yarnRadius);

}  // namespace knit
