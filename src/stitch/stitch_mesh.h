// Stitch meshes in the sense of Yuksel et al. 2012 ("Stitch Meshes for Modeling Knitted
// Clothing with Yarn-level Detail"): one face a stitch, course (row) and wale (column) edges,
// neighbours known; and the view-frustum query that lets later stages generate only the
// stitches a camera sees.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "stitch/loops.h"
#include "stitch/pattern.h"

namespace knit {

struct StitchFace {
  int row = 0, col = 0;
  Stitch type = Stitch::Knit;
  int left = -1, right = -1, below = -1, above = -1;  ///< neighbouring faces, -1 at the border
};

struct StitchEdge {
  int v0 = 0, v1 = 0;
  int faceA = -1, faceB = -1;  ///< faces on either side (-1 at the border)
  bool course = false;         ///< true: a course edge between rows; false: a wale edge between columns
};

/// A flat stitch mesh over the pattern's grid: vertices at the cell corners (mm, z = 0),
/// faces row-major from the bottom row.
struct StitchMesh {
  int rows = 0, cols = 0;
  double stitchWidth = 0, stitchHeight = 0;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<StitchFace> faces;
  std::vector<StitchEdge> edges;

  int face(int row, int col) const { return row * cols + col; }
  /// Bounds (mm) of the yarn of one stitch: its cell widened by how far its loop reaches into
  /// the neighbouring cells, and the loop depth plus one yarn radius in z.
  void stitchBounds(int face, const LoopShape& shape, double yarnRadius, Eigen::Vector3d& lo, Eigen::Vector3d& hi) const;
};

StitchMesh buildStitchMesh(const Pattern& pattern, double stitchWidth, double stitchHeight);

/// A perspective view frustum (pinhole camera), as planes n.x + d >= 0 inside.
struct ViewFrustum {
  std::vector<Eigen::Vector4d> planes;
  static ViewFrustum perspective(const Eigen::Vector3d& position, const Eigen::Vector3d& target,
                                 const Eigen::Vector3d& up, double fovDeg, double aspect);
  /// False only when the box lies entirely outside one plane (conservative).
  bool mayIntersect(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const;
};

/// The faces whose yarn may be seen by the camera (its bounds widened by `marginMm`, so
/// stitches just outside, which cast shadows into the view, are kept).
std::vector<int> visibleStitches(const StitchMesh& mesh, const LoopShape& shape, double yarnRadius,
                                 const ViewFrustum& frustum, double marginMm);

}  // namespace knit
