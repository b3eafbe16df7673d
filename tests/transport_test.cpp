// Light transport against known answers: transmittance through a homogeneous fiber slab
// equals Beer-Lambert with the direction-dependent extinction of Jakob et al. 2010, and an
// albedo-1 medium in a uniform environment returns the environment (the furnace test).
#include <gtest/gtest.h>

#include <cmath>

#include "render/integrator.h"
#include "render/microflake.h"

using namespace knit;

namespace {
Scene slabScene(float albedo, int res, int spp, FiberObject::PhaseFunction phase) {
  Scene sc;
  sc.object.phaseFunction = phase;
  sc.camera.position = Eigen::Vector3d(0, 0, 100);
  sc.camera.target = Eigen::Vector3d(0, 0, 0);
  sc.camera.fovDeg = 2.0;
  sc.camera.width = sc.camera.height = res;
  LightSpec env;
  env.type = LightSpec::Type::Environment;
  env.color = Rgb(1, 1, 1);
  sc.lights.push_back(env);
  sc.integrator.spp = spp;
  sc.integrator.maxDepth = 100000;
  sc.integrator.seed = 3;
  sc.object.albedo = Rgb(albedo, albedo, albedo);
  sc.object.roughness = 0.25;
  return sc;
}

struct Stats {
  double mean, stderr_;
};
Stats imageStats(const Film& f) {
  double s = 0, s2 = 0;
  for (const auto& p : f.pixels) {
    s += p.x();
    s2 += double(p.x()) * p.x();
  }
  const double n = double(f.pixels.size()), mean = s / n;
  return {mean, std::sqrt(std::max(0.0, s2 / n - mean * mean) / n)};
}
}  // namespace

class Transport : public ::testing::TestWithParam<FiberObject::PhaseFunction> {};
INSTANTIATE_TEST_SUITE_P(PhaseFunctions, Transport,
                         ::testing::Values(FiberObject::PhaseFunction::FiberMicroflake, FiberObject::PhaseFunction::Sggx,
                                           FiberObject::PhaseFunction::SggxDiffuse, FiberObject::PhaseFunction::Isotropic));

TEST_P(Transport, TransmittanceThroughASlabIsBeerLambert) {
  // Albedo 0: a camera ray reaches the environment only if it is not absorbed, so the image
  // is the slab's transmittance exp(-k rho sigma(|w.f|) L), for fibers across the view and
  // tilted 45 degrees toward it.
  const double h = 0.05;
  for (Eigen::Vector3f f : {Eigen::Vector3f(1, 0, 0), Eigen::Vector3f(0, 1, 1).normalized()}) {
    Scene sc = slabScene(0.0f, 32, 32, GetParam());
    const float rho = 0.015f;
    FiberVolume v = FiberVolume::uniformBox(h, Eigen::Vector3f(-5, -5, -0.5f), Eigen::Vector3f(5, 5, 0.5f), rho, f);
    const double L = 21 * h;  // voxel centres at z = -0.5 .. 0.5: 21 voxels
    // The projected area across the view direction z, from the phase function's own model.
    const double c = std::abs(f.z()), g = sc.object.roughness;
    const bool sggx = GetParam() == FiberObject::PhaseFunction::Sggx || GetParam() == FiberObject::PhaseFunction::SggxDiffuse;
    const double sigma = sggx                                                  ? std::sqrt(g * g * c * c + 1 - c * c) / M_PI
                         : GetParam() == FiberObject::PhaseFunction::Isotropic ? 0.25
                                                                               : FiberMicroflake(g).sigma(float(c));
    const double sigmaT = fiberExtinctionScale(sc.object.yarn, 1.0) * rho * sigma;
    const double expected = std::exp(-sigmaT * L);
    RenderOptions o;
    o.threads = 2;
    Stats st = imageStats(renderScene(sc, v, o));
    const double binomial = std::sqrt(expected * (1 - expected) / (32.0 * 32 * 32));
    EXPECT_NEAR(st.mean, expected, 4 * binomial) << "fiber direction " << f.transpose() << ", sigma_t " << sigmaT;
  }
}

TEST_P(Transport, FurnaceAlbedoOneMediumReturnsTheEnvironment) {
  // Every pixel's expectation is exactly the environment's radiance 1, however often light
  // scatters: next-event estimation with MIS, phase sampling, ratio tracking and roulette
  // must add up without gain or loss.
  Scene sc = slabScene(1.0f, 24, 64, GetParam());
  FiberVolume v = FiberVolume::uniformBox(0.05, Eigen::Vector3f(-3, -3, -1), Eigen::Vector3f(3, 3, 1), 0.02f,
                                          Eigen::Vector3f(1, 0.3f, 0.2f));
  RenderOptions o;
  o.threads = 2;
  Stats st = imageStats(renderScene(sc, v, o));
  EXPECT_NEAR(st.mean, 1.0, 4 * st.stderr_ + 1e-3) << "stderr " << st.stderr_;
}
