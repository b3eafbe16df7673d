#include "stitch/contacts.h"

#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Search_traits_adapter.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <boost/iterator/counting_iterator.hpp>
#include <cmath>
#include <stdexcept>

namespace knit {
namespace {

using Vec3 = Eigen::Vector3d;
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using PointMap = CGAL::Pointer_property_map<Point>::type;
using Traits = CGAL::Search_traits_adapter<size_t, PointMap, CGAL::Search_traits_3<Kernel>>;
using Tree = CGAL::Kd_tree<Traits>;
using Sphere = CGAL::Fuzzy_sphere<Traits>;

struct Segment {
  int curve, index;
  double arc0, length;  // arc length at the segment's start along its curve, and its length
};

}  // namespace

double adjacencyWindow(double yarnRadius) { return M_PI * yarnRadius; }

double segmentDistance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1, double& u, double& v) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double eps = 1e-18;
  if (a <= eps && e <= eps) {
    u = v = 0;
  } else if (a <= eps) {
    u = 0;
    v = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= eps) {
      v = 0;
      u = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      u = denom > eps * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      v = (b * u + f) / e;
      if (v < 0) {
        v = 0;
        u = std::clamp(-c / a, 0.0, 1.0);
      } else if (v > 1) {
        v = 1;
        u = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + u * d1) - (q0 + v * d2)).norm();
}

void forEachCloseSegmentPair(const Polylines& curves, double maxDistance, double arcWindow,
                             const std::function<void(const SegmentPair&)>& visit, const std::vector<char>* queryFrom) {
  std::vector<Segment> segs;
  std::vector<Point> mids;
  double longest = 0;
  for (int c = 0; c < int(curves.size()); ++c) {
    double arc = 0;
    const auto& pts = curves[c];
    for (int i = 0; i + 1 < int(pts.size()); ++i) {
      const double len = (pts[i + 1] - pts[i]).norm();
      segs.push_back({c, i, arc, len});
      const Vec3 m = 0.5 * (pts[i] + pts[i + 1]);
      mids.emplace_back(m.x(), m.y(), m.z());
      arc += len;
      longest = std::max(longest, len);
    }
  }
  if (segs.empty()) return;
  const PointMap pmap(mids.data());
  Tree tree(boost::counting_iterator<size_t>(0), boost::counting_iterator<size_t>(segs.size()), Tree::Splitter(),
            Traits(pmap));
  tree.build();
  // Two segments within maxDistance have midpoints within maxDistance + (la + lb) / 2.
  const double radius = maxDistance + longest;
  std::vector<size_t> hits;
  if (queryFrom && queryFrom->size() != segs.size()) throw std::invalid_argument("forEachCloseSegmentPair: one query flag per segment expected");
  for (size_t a = 0; a < segs.size(); ++a) {
    if (queryFrom && !(*queryFrom)[a]) continue;
    hits.clear();
    tree.search(std::back_inserter(hits), Sphere(mids[a], radius, 0.0, Traits(pmap)));
    std::sort(hits.begin(), hits.end());
    for (size_t b : hits) {
      // Each pair once: from its first segment, or from the only flagged one.
      if (b == a || (b < a && (!queryFrom || (*queryFrom)[b]))) continue;
      const Segment& sa = segs[std::min(a, b)];
      const Segment& sb = segs[std::max(a, b)];
      double u, v;
      const double d = segmentDistance(curves[sa.curve][sa.index], curves[sa.curve][sa.index + 1], curves[sb.curve][sb.index],
                                       curves[sb.curve][sb.index + 1], u, v);
      if (d >= maxDistance) continue;
      if (sa.curve == sb.curve && std::abs((sa.arc0 + u * sa.length) - (sb.arc0 + v * sb.length)) < arcWindow) continue;
      visit({sa.curve, sa.index, sb.curve, sb.index, u, v, d});
    }
  }
}

std::vector<SegmentPair> closeSegmentPairs(const Polylines& curves, double maxDistance, double arcWindow) {
  std::vector<SegmentPair> out;
  forEachCloseSegmentPair(curves, maxDistance, arcWindow, [&](const SegmentPair& p) { out.push_back(p); });
  return out;
}

ContactReport contactReport(const Polylines& curves, double yarnRadius) {
  ContactReport rep;
  forEachCloseSegmentPair(curves, 2 * yarnRadius, adjacencyWindow(yarnRadius), [&](const SegmentPair& p) {
    rep.minDistance = std::min(rep.minDistance, p.distance);
    ++rep.overlappingPairs;
  });
  if (rep.overlappingPairs) rep.worstOverlap = std::max(0.0, 2 * yarnRadius - rep.minDistance);
  return rep;
}

}  // namespace knit
