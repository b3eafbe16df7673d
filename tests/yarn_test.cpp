// Properties of the hierarchical yarn generator (Ch. 5.4.1) measured from its curves.
#include <gtest/gtest.h>

#include <cmath>

#include "yarn/flyaways.h"
#include "yarn/generator.h"
#include "yarn_fixtures.h"

using namespace knit;

namespace {
YarnParams testYarn() {
  YarnParams p = regularYarn(20);
  p.flyaways.count = YarnParams().flyaways.count;  // FiberAndPlyCounts counts the default flyaways
  return p;
}

/// Centre of the fibers of ply k (fibers are emitted ply by ply) at vertex i.
Eigen::Vector3d plyCentre(const FiberSet& f, int ply, int perPly, size_t i) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int k = 0; k < perPly; ++k) c += f[ply * perPly + k].points[i].cast<double>();
  return c / perPly;
}
}  // namespace

TEST(Yarn, FiberAndPlyCounts) {
  YarnParams p = testYarn();
  FiberSet f = generateRawYarn(p, 10.0, 1);
  ASSERT_EQ(f.size(), size_t(p.plyCount * p.fibersPerPly));
  FlyawayStats st;
  FiberSet g = generateYarn(p, 48.0, 1, &st);  // g = 120 per 24 mm: 240 flyaways
  EXPECT_EQ(st.loops + st.hairs + st.rejected, 240);
  EXPECT_EQ(g.size(), f.size() + size_t(st.loops + st.hairs));
  for (const auto& fib : f) {
    EXPECT_FLOAT_EQ(fib.radiusX, float(p.fiberRadiusX));
    EXPECT_EQ(fib.points.size(), f[0].points.size());
  }
}

TEST(Yarn, SameSeedSameFibers) {
  YarnParams p = testYarn();
  p.jitterXY = 0.02;
  p.jitterZ = 0.01;
  p.migration = 0.2;
  FiberSet a = generateRawYarn(p, 5.0, 42), b = generateRawYarn(p, 5.0, 42), c = generateRawYarn(p, 5.0, 43);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].points, b[i].points);
  EXPECT_NE(a[5].points, c[5].points);
}

TEST(Yarn, PlyPitchAndRadiusMatchParameters) {
  // The ply centre winds around the yarn axis at radius R_ply, completing one turn per
  // alpha_ply of height (Eq. 5.4-5.7).
  YarnParams p = testYarn();
  const double length = 3 * p.plyPitch;
  FiberSet f = generateRawYarn(p, length, 5);
  const size_t n = f[0].points.size();
  double radiusSum = 0, unwrapped = 0, prev = 0;
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3d c = plyCentre(f, 0, p.fibersPerPly, i);
    radiusSum += std::hypot(c.x(), c.y());
    double ang = std::atan2(c.x(), c.y());
    if (i > 0) {
      double d = ang - prev;
      while (d > M_PI) d -= 2 * M_PI;
      while (d < -M_PI) d += 2 * M_PI;
      unwrapped += d;
    }
    prev = ang;
  }
  Eigen::Vector3d c0 = plyCentre(f, 0, p.fibersPerPly, 0), c1 = plyCentre(f, 0, p.fibersPerPly, n - 1);
  double measuredPitch = 2 * M_PI * (c1.z() - c0.z()) / unwrapped;
  EXPECT_NEAR(measuredPitch, p.plyPitch, 0.01 * p.plyPitch);
  EXPECT_NEAR(radiusSum / n, p.plyTwistRadius, 0.01 * p.plyTwistRadius);
}

TEST(Yarn, FiberPitchInsideThePlyMatchesAlpha) {
  // In the seed's local-frame mapping (Fig. 5.4c) a fiber winds around its ply's centre in
  // the plane perpendicular to the ply's own path, with the fiber pitch alpha (negative:
  // the opposite twist to the plies). Measured in the ply frame (u, u x T), u the radial
  // direction of the ply centre and T its tangent.
  YarnParams p = testYarn();
  p.fibersPerPly = 40;
  const double length = 3 * std::abs(p.fiberPitch);
  FiberSet f = generateRawYarn(p, length, 11);
  const int outer = p.fibersPerPly - 1;  // on the disc's rim (Eq. 5.3, r_i = r at i = N)
  const size_t n = f[0].points.size();
  double unwrapped = 0, prev = 0;
  double z0 = 0, z1 = 0;
  for (size_t i = 1; i + 1 < n; ++i) {
    Eigen::Vector3d c = plyCentre(f, 0, p.fibersPerPly, i);
    Eigen::Vector3d T = (plyCentre(f, 0, p.fibersPerPly, i + 1) - plyCentre(f, 0, p.fibersPerPly, i - 1)).normalized();
    Eigen::Vector3d u = Eigen::Vector3d(c.x(), c.y(), 0).normalized(), v = u.cross(T);
    Eigen::Vector3d d = f[outer].points[i].cast<double>() - c;
    double ang = std::atan2(d.dot(u), d.dot(v));
    if (i > 1) {
      double dd = ang - prev;
      while (dd > M_PI) dd -= 2 * M_PI;
      while (dd < -M_PI) dd += 2 * M_PI;
      unwrapped += dd;
    } else {
      z0 = f[outer].points[i].z();
    }
    z1 = f[outer].points[i].z();
    prev = ang;
  }
  double measured = 2 * M_PI * (z1 - z0) / unwrapped;
  EXPECT_LT(measured, 0);  // opposite sign to alpha_ply > 0
  EXPECT_NEAR(measured, p.fiberPitch, 0.02 * std::abs(p.fiberPitch));
}

TEST(Yarn, PlyCrossSectionIsEllipseWithRatio) {
  // Fibers of one ply lie in an ellipse of radii (r_y, r_x) about the ply centre, in the
  // plane perpendicular to the ply's path: the spread along the radial direction u is
  // r_y / r_x times the spread along u x T (the squeeze of Fig. 5.1c, short axis toward the
  // yarn centre).
  YarnParams p = testYarn();
  p.fibersPerPly = 200;
  p.plyRadiusX = 0.3;
  p.plyRadiusY = 0.15;
  FiberSet f = generateRawYarn(p, 1.0, 3);
  Eigen::Vector3d c = plyCentre(f, 0, p.fibersPerPly, 1);
  Eigen::Vector3d T = (plyCentre(f, 0, p.fibersPerPly, 2) - plyCentre(f, 0, p.fibersPerPly, 0)).normalized();
  Eigen::Vector3d radial = Eigen::Vector3d(c.x(), c.y(), 0).normalized(), tangential = radial.cross(T);
  double maxR = 0, maxT = 0;
  for (int k = 0; k < p.fibersPerPly; ++k) {
    Eigen::Vector3d d = f[k].points[1].cast<double>() - c;
    maxR = std::max(maxR, std::abs(d.dot(radial)));
    maxT = std::max(maxT, std::abs(d.dot(tangential)));
  }
  EXPECT_NEAR(maxR / maxT, p.plyRadiusY / p.plyRadiusX, 0.08);
  EXPECT_NEAR(maxT, p.plyRadiusX, 0.05 * p.plyRadiusX);
}
