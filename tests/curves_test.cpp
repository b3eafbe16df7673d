// The curve reference: Embree round curves hit where a cylinder is, random explicit fibers
// block light as the voxel medium's Beer–Lambert law says, and the fiber surface's rough
// specular reflector is normalized, reciprocal and sampled by its pdf.
#include <gtest/gtest.h>

#include <cmath>

#include "core/random.h"
#include "render/fiber_bsdf.h"
#include "render/fiber_curves.h"
#include "render/integrator.h"
#include "render/phase/fiber_microflake.h"
#include "scene/scene.h"
#include "yarn/yarn_params.h"

using namespace knit;
using V = Eigen::Vector3f;

namespace {
Fiber straightFiber(const V& a, const V& b, float radius, int steps) {
  Fiber f;
  f.radiusX = f.radiusY = radius;
  for (int i = 0; i <= steps; ++i) f.points.push_back(a + (b - a) * (float(i) / steps));
  return f;
}
}  // namespace

TEST(Curves, HitsACylinderWhereItIs) {
  // One fiber along x at y = z = 0, radius 0.1: a ray down -z at height 10 and offset y hits
  // at t = 10 - sqrt(R^2 - y^2), with the cylinder's normal and the fiber's tangent.
  const float R = 0.1f;
  FiberCurves c;
  c.addFibers({straightFiber(V(-5, 0, 0), V(5, 0, 0), R, 50)});
  c.commit();
  EXPECT_EQ(c.segments(), 50u);
  for (float y : {0.f, 0.05f, -0.08f, 0.099f}) {
    FiberCurves::Hit h;
    ASSERT_TRUE(c.intersect(V(0.37f, y, 10), V(0, 0, -1), 0, 100, h)) << y;
    const float zs = std::sqrt(R * R - y * y);
    EXPECT_NEAR(h.t, 10 - zs, 1e-4) << y;
    EXPECT_NEAR(h.normal.y(), y / R, 2e-3) << y;
    EXPECT_NEAR(h.normal.z(), zs / R, 2e-3) << y;
    EXPECT_NEAR(std::abs(h.tangent.x()), 1, 1e-6);
    EXPECT_TRUE(c.occluded(V(0.37f, y, 10), V(0, 0, -1), 0, 100));
    EXPECT_FALSE(c.occluded(V(0.37f, y, 10), V(0, 0, -1), 0, 9.5f));  // stops short of the fiber
  }
  FiberCurves::Hit h;
  EXPECT_FALSE(c.intersect(V(0, 0.11f, 10), V(0, 0, -1), 0, 100, h));
  EXPECT_FALSE(c.intersect(V(6, 0, 10), V(0, 0, -1), 0, 100, h));  // beyond the fiber's end cap
}

TEST(Curves, RandomFibersBlockLightAsTheMediumsBeerLambert) {
  // N fibers along x at uniform random (y, z) in a slab [0, Y] x [0, D]: a ray along z sees
  // a Poisson number of them, mean 2 R N / Y, so T = exp(-2 R N / Y). The voxel medium says
  // T = exp(-k rho sigma D) with k = 2 / R (fiberExtinctionScale), rho = N pi R^2 / (Y D)
  // and sigma the fiber microflake's projected area across the fibers (1/pi for a thin
  // lobe): the same law, if the medium's extinction is right for explicit fibers.
  const float R = 0.01f, Y = 4, D = 2;
  const int N = 300;
  Rng rng(11, 0);
  FiberSet fibers;
  for (int i = 0; i < N; ++i) {
    // y over a band wider than the rays' [0.5, Y - 0.5], so no ray sees the band's edge
    const float y = -0.5f + (Y + 1) * rng.uniformF(), z = D * rng.uniformF();
    fibers.push_back(straightFiber(V(-1, y, z), V(3, y, z), R, 8));
  }
  FiberCurves c;
  c.addFibers(fibers);
  c.commit();
  const int rays = 40000;
  int through = 0;
  for (int i = 0; i < rays; ++i) {
    const V o(2 * rng.uniformF(), 0.5f + (Y - 1) * rng.uniformF(), D + 1);
    through += !c.occluded(o, V(0, 0, -1), 0, D + 2);
  }
  YarnParams yarn;
  yarn.fiberRadiusX = yarn.fiberRadiusY = R;
  const double k = fiberExtinctionScale(yarn, 1.0);
  const double rho = N * M_PI * R * R / ((Y + 1) * D);  // the fibers fill a band Y + 1 wide
  const double sigma = FiberMicroflake(0.05).sigma(0.f);
  const double expected = std::exp(-k * rho * sigma * D);
  const double T = double(through) / rays, se = std::sqrt(expected * (1 - expected) / rays);
  EXPECT_GT(expected, 0.1);  // a slab neither clear nor opaque
  EXPECT_LT(expected, 0.6);
  EXPECT_NEAR(T, expected, 4 * se + 0.01 * expected) << "expected exp(-" << k * rho * sigma * D << ")";
}

TEST(FiberBsdf, ReciprocalNormalizedAndSampledByItsPdf) {
  const V n(0, 0, 1);
  for (float gamma : {0.1f, 0.25f}) {
    RoughSpecular b(gamma);
    Rng rng(3, uint64_t(gamma * 100));
    const V wi = V(0.4f, 0.1f, 0.9f).normalized();
    // Reciprocity of the BRDF: eval / |n.wo| is symmetric.
    for (int i = 0; i < 20; ++i) {
      const V a = V(rng.uniformF() - 0.5f, rng.uniformF() - 0.5f, rng.uniformF() + 0.05f).normalized();
      const V c = V(rng.uniformF() - 0.5f, rng.uniformF() - 0.5f, rng.uniformF() + 0.05f).normalized();
      EXPECT_NEAR(b.eval(n, a, c) / c.z(), b.eval(n, c, a) / a.z(), 1e-4f * (1 + b.eval(n, a, c) / c.z()));
    }
    // The reflected energy: the integral of eval over the hemisphere (midpoint quadrature in
    // (cos theta, phi)) equals the mean sample weight, and the pdf integrates to at most 1.
    double energy = 0, pdfMass = 0;
    const int nt = 800, np = 800;
    for (int it = 0; it < nt; ++it)
      for (int ip = 0; ip < np; ++ip) {
        const double ct = (it + 0.5) / nt, st = std::sqrt(1 - ct * ct), ph = 2 * M_PI * (ip + 0.5) / np;
        const V wo(float(st * std::cos(ph)), float(st * std::sin(ph)), float(ct));
        const double dw = (1.0 / nt) * (2 * M_PI / np);
        energy += b.eval(n, wi, wo) * dw;
        pdfMass += b.pdf(n, wi, wo) * dw;
      }
    double mc = 0;
    const int samples = 400000;
    for (int i = 0; i < samples; ++i) {
      V wo;
      float pdf;
      const float w = b.sample(n, wi, rng, wo, pdf);
      if (w > 0) {
        EXPECT_NEAR(pdf, b.pdf(n, wi, wo), 1e-3f * pdf);
        mc += w;
      }
    }
    mc /= samples;
    EXPECT_NEAR(mc, energy, 0.01 * energy) << gamma;
    EXPECT_LE(pdfMass, 1.0 + 1e-3);
    EXPECT_GT(pdfMass, 0.9);
    EXPECT_GT(energy, 0.85);  // Smith shadowing-masking loses little at this incidence
    EXPECT_LE(energy, 1.0 + 1e-3);
  }
}
