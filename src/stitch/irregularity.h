// Hand-knit irregularity: no two hand-knitted stitches are the same size, and the tension
// changes from row to row. Modeled as one smooth in-plane displacement of the whole patch, so
// that every loop stays pulled through the loop below it (neighbouring stitches move together)
// and the centerline stays C1:
//   x' = x + dx(x, y),   y' = Y(y) + dy(x, y)
// dx, dy: bicubic Catmull-Rom interpolation of independent normal displacements at the stitch
// centres (standard deviation `stitchJitter` stitch widths / heights); Y: Catmull-Rom
// interpolation of the row boundaries when each row's height is h (1 + e_r), e_r normal with
// standard deviation `rowJitter` (uneven tension). Both deviates are clipped at 2.5 sigma.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace knit {

struct Irregularity {
  double stitchJitter = 0;  ///< per-stitch displacement, standard deviation in stitch sizes
  double rowJitter = 0;     ///< per-row height change, standard deviation as a fraction of h
  uint64_t seed = 1;
  bool none() const { return stitchJitter == 0 && rowJitter == 0; }
};

class PatchWarp {
 public:
  PatchWarp() = default;  ///< the identity
  PatchWarp(const Irregularity& irr, int rows, int cols, double stitchWidth, double stitchHeight);

  /// Template layout (mm, patch plane) -> knitted position.
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const;
  /// The inverse, by fixed-point iteration (the displacement's slope is far below 1).
  Eigen::Vector2d invert(const Eigen::Vector2d& q) const;
  /// Where the centre of stitch (row, col) lies after the warp.
  Eigen::Vector2d stitchCentre(int row, int col) const;
  /// Largest displacement anywhere in the patch (mm), for culling margins.
  double maxDisplacement() const { return maxDisp_; }
  bool identity() const { return identity_; }

 private:
  bool identity_ = true;
  int rows_ = 0, cols_ = 0;
  double w_ = 1, h_ = 1, maxDisp_ = 0;
  std::vector<double> rowEdge_;       ///< y of row boundaries 0..rows (extended by one each side)
  std::vector<Eigen::Vector2d> node_; ///< displacements at stitch centres, (rows+4) x (cols+4) with padding
  Eigen::Vector2d nodeAt(int r, int c) const;
};

}  // namespace knit
