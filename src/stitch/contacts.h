// Close pairs of yarn centerline segments, found with a CGAL k-d tree: the query behind the
// relaxation of yarn contacts (relax.h) and the report of how far yarn still passes through
// yarn.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <limits>
#include <vector>

namespace knit {

/// Polylines, one per yarn (a row of the patch), points in mm.
using Polylines = std::vector<std::vector<Eigen::Vector3d>>;

/// Two segments and their closest points: segment `segA` of curve `curveA` runs from point
/// segA to segA + 1, the closest point at parameter u in [0, 1]; likewise (curveB, segB, v).
struct SegmentPair {
  int curveA = 0, segA = 0, curveB = 0, segB = 0;
  double u = 0, v = 0;
  double distance = 0;  ///< between the closest points (mm)
};

/// Every pair of non-adjacent segments closer than `maxDistance` (mm). Two pieces of one
/// curve are adjacent, and never reported, when their closest points lie less than
/// `arcWindow` (mm) apart along the curve: a yarn of radius r that bends no tighter than r
/// keeps every point at least 2r from the yarn more than pi r away along its own path, so
/// `arcWindow` = pi r leaves out exactly the pairs that are close because they are one piece.
/// Candidates come from a CGAL k-d tree over the segment midpoints, searched with a sphere of
/// radius maxDistance + the longest segment; the exact segment distance decides. Sorted by
/// (curveA, segA, curveB, segB), with curveA < curveB or (curveA == curveB and segA < segB).
std::vector<SegmentPair> closeSegmentPairs(const Polylines& curves, double maxDistance, double arcWindow);

/// The same pairs, handed to `visit` one at a time instead of stored (a template patch of
/// 100x100 stitches has millions of them). With `queryFrom` (one flag per segment, curve by
/// curve), only pairs with at least one flagged segment.
void forEachCloseSegmentPair(const Polylines& curves, double maxDistance, double arcWindow,
                             const std::function<void(const SegmentPair&)>& visit,
                             const std::vector<char>* queryFrom = nullptr);

/// How far yarn of radius r passes through yarn: the smallest distance between non-adjacent
/// segments (arc window pi r) against the 2r at which two yarns touch.
struct ContactReport {
  double minDistance = std::numeric_limits<double>::infinity();  ///< mm; infinity if no pair is within 2r
  double worstOverlap = 0;     ///< max(0, 2r - minDistance) in mm
  size_t overlappingPairs = 0;  ///< segment pairs closer than 2r
  double minDistanceInRadii(double yarnRadius) const { return minDistance / yarnRadius; }
};
ContactReport contactReport(const Polylines& curves, double yarnRadius);

/// The adjacency window of contactReport and the relaxation: pi yarn radii.
double adjacencyWindow(double yarnRadius);

/// Closest points of segments [p0, p1] and [q0, q1]: parameters u, v in [0, 1]; returns the
/// distance (Ericson, "Real-Time Collision Detection", Sec. 5.1.9).
double segmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                       const Eigen::Vector3d& q1, double& u, double& v);

}  // namespace knit
