#include "stitch/stitch_mesh.h"

#include <cmath>

namespace knit {

StitchMesh buildStitchMesh(const Pattern& p, double w, double h) {
  StitchMesh m;
  m.rows = p.rows;
  m.cols = p.cols;
  m.stitchWidth = w;
  m.stitchHeight = h;
  auto vid = [&](int r, int c) { return r * (p.cols + 1) + c; };
  for (int r = 0; r <= p.rows; ++r)
    for (int c = 0; c <= p.cols; ++c) m.vertices.emplace_back(c * w, r * h, 0.0);
  for (int r = 0; r < p.rows; ++r)
    for (int c = 0; c < p.cols; ++c) {
      StitchFace f;
      f.row = r;
      f.col = c;
      f.type = p.at(r, c);
      f.left = c > 0 ? m.face(r, c - 1) : -1;
      f.right = c + 1 < p.cols ? m.face(r, c + 1) : -1;
      f.below = r > 0 ? m.face(r - 1, c) : -1;
      f.above = r + 1 < p.rows ? m.face(r + 1, c) : -1;
      m.faces.push_back(f);
    }
  // Course edges: the horizontal edges between rows (the yarn of a row runs along them).
  for (int r = 0; r <= p.rows; ++r)
    for (int c = 0; c < p.cols; ++c)
      m.edges.push_back({vid(r, c), vid(r, c + 1), r > 0 ? m.face(r - 1, c) : -1, r < p.rows ? m.face(r, c) : -1, true});
  // Wale edges: the vertical edges between columns.
  for (int r = 0; r < p.rows; ++r)
    for (int c = 0; c <= p.cols; ++c)
      m.edges.push_back({vid(r, c), vid(r + 1, c), c > 0 ? m.face(r, c - 1) : -1, c < p.cols ? m.face(r, c) : -1, false});
  return m;
}

void StitchMesh::stitchBounds(int fi, const LoopShape& s, double R, Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  const StitchFace& f = faces[fi];
  // The loop spans x over its cell plus the head's bulb, y from its sinkers (b below the
  // row's middle) to its head (b above), z over the loop depth.
  const double b = s.loopHeight * stitchHeight;
  const double yMid = (f.row + 0.5) * stitchHeight;
  lo = Eigen::Vector3d(f.col * stitchWidth - 0.25 * stitchWidth - R, yMid - b - R, -s.depth - R);
  hi = Eigen::Vector3d((f.col + 1) * stitchWidth + 0.25 * stitchWidth + R, yMid + b + R, s.depth + R);
}

ViewFrustum ViewFrustum::perspective(const Eigen::Vector3d& pos, const Eigen::Vector3d& target, const Eigen::Vector3d& upHint,
                                     double fovDeg, double aspect) {
  const Eigen::Vector3d fwd = (target - pos).normalized();
  const Eigen::Vector3d right = fwd.cross(upHint).normalized(), up = right.cross(fwd);
  const double ty = std::tan(fovDeg * M_PI / 360.0), tx = ty * aspect;
  ViewFrustum f;
  auto add = [&](const Eigen::Vector3d& n) { f.planes.emplace_back(n.x(), n.y(), n.z(), -n.dot(pos)); };
  // Inward normals of the four side planes through the eye, and the near plane.
  // The right plane holds the eye, up and the edge direction fwd + tx right; its inward normal
  // is tx fwd - right. Likewise for the others.
  add((tx * fwd - right).normalized());
  add((tx * fwd + right).normalized());
  add((ty * fwd - up).normalized());
  add((ty * fwd + up).normalized());
  add(fwd);
  return f;
}

bool ViewFrustum::mayIntersect(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const {
  for (const auto& p : planes) {
    // The box corner farthest along the plane normal.
    Eigen::Vector3d c(p.x() >= 0 ? hi.x() : lo.x(), p.y() >= 0 ? hi.y() : lo.y(), p.z() >= 0 ? hi.z() : lo.z());
    if (p.head<3>().dot(c) + p.w() < 0) return false;
  }
  return true;
}

std::vector<int> visibleStitches(const StitchMesh& m, const LoopShape& s, double R, const ViewFrustum& f, double margin) {
  std::vector<int> out;
  Eigen::Vector3d lo, hi;
  for (int i = 0; i < int(m.faces.size()); ++i) {
    m.stitchBounds(i, s, R, lo, hi);
    if (f.mayIntersect(lo - Eigen::Vector3d::Constant(margin), hi + Eigen::Vector3d::Constant(margin))) out.push_back(i);
  }
  return out;
}

}  // namespace knit
