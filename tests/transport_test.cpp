// Light transport against known answers: transmittance through a homogeneous fiber slab
// equals Beer-Lambert with the direction-dependent extinction of Jakob et al. 2010; an
// albedo-1 medium in a uniform environment returns the environment, alone and above a white
// ground (the furnace tests); the diffuse ground under an environment, a sun and sphere lights
// (next-event estimation and BRDF sampling joined by MIS) is its closed form per pixel.
#include <gtest/gtest.h>

#include <cmath>

#include "camera_fixtures.h"
#include "render/integrator.h"
#include "render/medium.h"
#include "render/phase/fiber_microflake.h"

using namespace knit;

namespace {
Scene slabScene(float albedo, int res, int spp, PhaseKind phase) {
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

class Transport : public ::testing::TestWithParam<PhaseKind> {};
INSTANTIATE_TEST_SUITE_P(PhaseFunctions, Transport,
                         ::testing::Values(PhaseKind::FiberMicroflake, PhaseKind::Sggx,
                                           PhaseKind::SggxDiffuse, PhaseKind::Isotropic));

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
    const bool sggx = GetParam() == PhaseKind::Sggx || GetParam() == PhaseKind::SggxDiffuse;
    const double sigma = sggx                                                  ? std::sqrt(g * g * c * c + 1 - c * c) / M_PI
                         : GetParam() == PhaseKind::Isotropic ? 0.25
                                                                               : FiberMicroflake(g).sigma(float(c));
    const double sigmaT = fiberExtinctionScale(sc.object.yarn, 1.0) * rho * sigma;
    const double expected = std::exp(-sigmaT * L);
    RenderOptions o;
    o.threads = 2;
    Stats st = imageStats(renderScene(sc.renderSpec(), v, o));
    const double binomial = std::sqrt(expected * (1 - expected) / (32.0 * 32 * 32));
    EXPECT_NEAR(st.mean, expected, 4 * binomial) << "fiber direction " << f.transpose() << ", sigma_t " << sigmaT;
  }
}

TEST(ShadowRays, TransmittanceIsBeerLambertAndNoNoisierThanDeltaTracking) {
  // The shadow rays' estimator (Medium::transmittance: ratio tracking with roulette in a weight
  // window) along rays through a uniform slab of fibers along them, whose projected area is
  // about a third of the majorant's (sigma across the fibers): its mean is the slab's
  // exp(-k rho sigma L) within 4 standard errors at optical depths from 0.3 to 6, every value
  // is 0 or at least the window, and its variance is below delta tracking's T (1 - T), the
  // estimator whose every real collision ends the ray (the two are one where the majorant is
  // the extinction itself).
  const double h = 0.05;
  const Eigen::Vector3f f(0, 0, 1);
  FiberMaterial m;
  m.roughness = 0.25;
  const double sigma = FiberMicroflake(float(m.roughness)).sigma(1.f);
  ASSERT_LT(sigma, 0.5 * FiberMicroflake(float(m.roughness)).sigmaMax());
  for (const double depth : {0.3, 1.0, 3.0, 6.0}) {
    const double L = 21 * h;  // voxel centres at z = -0.5 .. 0.5
    const float rho = 0.02f;
    m.extinctionScale = float(depth / (rho * sigma * L));
    const FiberVolume v = FiberVolume::uniformBox(h, Eigen::Vector3f(-1, -1, -0.5f), Eigen::Vector3f(1, 1, 0.5f), rho, f);
    const MajorantGrid grid = v.majorants(4);
    const transport::Medium medium(grid, m);
    FiberVolume::Sampler sampler(v);
    Rng rng(5, uint64_t(depth * 100));
    const int n = 200000;
    double sum = 0, sum2 = 0;
    bool inWindow = true;
    for (int i = 0; i < n; ++i) {
      // Straight up through the slab from below it, at a random point of its middle.
      const transport::Ray r{Eigen::Vector3f(0.5f * (rng.uniformF() - 0.5f), 0.5f * (rng.uniformF() - 0.5f), -2), Eigen::Vector3f(0, 0, 1)};
      const double t = medium.transmittance(sampler, r, 10.f, rng);
      inWindow = inWindow && (t == 0 || (t >= transport::Medium::kShadowWindow - 1e-6 && t <= 1));
      sum += t, sum2 += t * t;
    }
    const double mean = sum / n, var = sum2 / n - mean * mean, expected = std::exp(-depth);
    EXPECT_NEAR(mean, expected, 4 * std::sqrt(var / n) + 1e-4) << "optical depth " << depth;
    EXPECT_TRUE(inWindow) << "optical depth " << depth;
    EXPECT_LT(var, expected * (1 - expected)) << "optical depth " << depth;
  }
}

TEST(ShadowRays, RouletteOnSmallContributionsIsUnbiasedAndTracksLess) {
  // A slab of fibers under a sun and an environment, seen from above: with the shadow-ray
  // roulette (its reference from the pilot) and without, on independent seeds, the two images
  // agree per pixel within their standard errors (mean z^2 near 1, no channel's mean off by 4
  // of its standard errors), and the roulette spends fewer medium lookups, by more than its
  // variance grows (here 0.91x the lookups at 1.03x the variance).
  Scene sc = slabScene(0.8f, 16, 256, PhaseKind::FiberMicroflake);
  LightSpec sun;
  sun.direction = Eigen::Vector3d(0.4, -0.3, 0.8).normalized();
  sun.color = Rgb(3.0f, 2.0f, 1.0f);
  sc.lights.push_back(sun);
  const FiberVolume v = FiberVolume::uniformBox(0.05, Eigen::Vector3f(-4, -4, -0.5f), Eigen::Vector3f(4, 4, 0.5f), 0.02f,
                                                Eigen::Vector3f(1, 0.4f, 0.1f).normalized());
  RenderOptions o;
  o.threads = 2;
  Film varOn, varOff;
  RenderStats on, off;
  o.variance = &varOn;
  const Film imgOn = renderScene(sc.renderSpec(), v, o, &on);
  sc.integrator.seed = 4;
  o.variance = &varOff;
  o.shadowRoulette = false;
  const Film imgOff = renderScene(sc.renderSpec(), v, o, &off);
  EXPECT_GT(on.shadowReference, 0.f);
  EXPECT_EQ(off.shadowReference, 0.f);
  // Fewer lookups, and less of what the reference minimizes: cost (in lookups) times variance.
  EXPECT_LT(on.mediumLookups, off.mediumLookups);
  double meanVarOn = 0, meanVarOff = 0;
  for (size_t i = 0; i < varOn.pixels.size(); ++i) {
    meanVarOn += varOn.pixels[i].sum();
    meanVarOff += varOff.pixels[i].sum();
  }
  EXPECT_LT(double(on.mediumLookups) * meanVarOn, double(off.mediumLookups) * meanVarOff);
  double z2 = 0;
  for (int c = 0; c < 3; ++c) {
    double d = 0, var = 0;
    for (size_t i = 0; i < imgOn.pixels.size(); ++i) {
      const double vi = double(varOn.pixels[i][c]) + varOff.pixels[i][c];
      z2 += std::pow(imgOn.pixels[i][c] - imgOff.pixels[i][c], 2) / vi;
      d += imgOn.pixels[i][c] - imgOff.pixels[i][c];
      var += vi;
    }
    EXPECT_LT(std::abs(d), 4 * std::sqrt(var)) << "channel " << c;
  }
  z2 /= 3.0 * double(imgOn.pixels.size());
  // 768 values of z^2, each about chi-square with one degree of freedom: their mean has a
  // standard deviation near sqrt(2 / 768) = 0.05.
  EXPECT_NEAR(z2, 1.0, 0.25);
}

TEST(Majorants, CellsAreTheFinestWhoseGridTheMediumAffords) {
  // A compact box of fibers gets cells of 2 voxels; the same few fibers spread along the
  // diagonal of a box 40 mm wide (a bounding box of 800^3 voxels, 4 bytes a cell of it) would
  // need a cell grid larger than an eighth of the medium at cells of 2 and of 4, and gets 8.
  const FiberVolume compact = FiberVolume::uniformBox(0.05, Eigen::Vector3f(-1, -1, -0.5f), Eigen::Vector3f(1, 1, 0.5f), 0.02f,
                                                      Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(majorantBlock(compact, 0), 2);
  EXPECT_EQ(majorantBlock(compact, 8), 8);  // a side asked for is kept
  FiberSet f(3);
  for (int i = 0; i < 3; ++i) {
    f[i].radiusX = f[i].radiusY = 0.02f;
    for (int k = 0; k <= 10; ++k) f[i].points.emplace_back(20.f * i + 0.1f * k, 20.f * i, 20.f * i);
  }
  FiberVolume sparse(0.05);
  sparse.addFibers(f);
  sparse.finalize();
  for (int side : {2, 4}) EXPECT_GT(4.0 * double(sparse.majorantCellCount(side)), double(sparse.memoryBytes()) / 8) << side;
  EXPECT_EQ(majorantBlock(sparse, 0), 8);
  // The count is the cell grid's own.
  const MajorantGrid g = compact.majorants(2);
  EXPECT_EQ(compact.majorantCellCount(2), size_t(g.dims.x()) * g.dims.y() * g.dims.z());
}

namespace {
// The furnace: an albedo-1 box of fibers (6 x 6 x 2 mm) under the scene's environment of
// radiance 1; the image's mean must be 1 within 4 standard errors.
void expectFurnace(const Scene& sc) {
  FiberVolume v = FiberVolume::uniformBox(0.05, Eigen::Vector3f(-3, -3, -1), Eigen::Vector3f(3, 3, 1), 0.02f,
                                          Eigen::Vector3f(1, 0.3f, 0.2f));
  RenderOptions o;
  o.threads = 2;
  Stats st = imageStats(renderScene(sc.renderSpec(), v, o));
  EXPECT_NEAR(st.mean, 1.0, 4 * st.stderr_ + 1e-3) << "stderr " << st.stderr_;
}
}  // namespace

TEST_P(Transport, FurnaceAlbedoOneMediumReturnsTheEnvironment) {
  // Every pixel's expectation is exactly the environment's radiance 1, however often light
  // scatters: next-event estimation with MIS, phase sampling, ratio tracking and roulette
  // must add up without gain or loss.
  Scene sc = slabScene(1.0f, 24, 64, GetParam());
  expectFurnace(sc);
}

TEST_P(Transport, FurnaceAboveAWhiteGroundReturnsTheEnvironment) {
  // A white Lambertian ground reflects a uniform radiance field unchanged, and an albedo-1
  // medium keeps it uniform: every pixel, on the medium, on the ground beside it or through
  // both, expects exactly the environment's 1, however often light goes between them.
  Scene sc = slabScene(1.0f, 24, 64, GetParam());
  sc.camera.fovDeg = 6.0;  // the 6 mm box and the ground around it
  sc.ground.enabled = true;
  sc.ground.heightMm = -1.5;
  sc.ground.albedo = Rgb(1, 1, 1);
  expectFurnace(sc);
}

namespace {

/// A camera straight down on the ground z = 0 of albedo a, from height h; no medium.
Scene groundScene(const Rgb& albedo, int res, int spp) {
  Scene sc;
  sc.camera.position = Eigen::Vector3d(0, 0, 200);
  sc.camera.target = Eigen::Vector3d(0, 0, 0);
  sc.camera.up = Eigen::Vector3d(0, 1, 0);
  sc.camera.fovDeg = 6.0;
  sc.camera.width = sc.camera.height = res;
  sc.integrator.spp = spp;
  sc.integrator.seed = 9;
  sc.ground.enabled = true;
  sc.ground.heightMm = 0;
  sc.ground.albedo = albedo;
  return sc;
}


/// Mean z^2 and mean z of the image against want(x, y) per pixel and channel, each z the
/// pixel's error over the standard error of its mean.
template <class Want>
std::pair<double, double> zStats(const Film& img, const Film& var, Want want) {
  double z2 = 0, zSum = 0;
  int n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Eigen::Array3d w = want(x, y);
      for (int c = 0; c < 3; ++c) {
        const double z = (img.at(x, y)[c] - w[c]) / std::sqrt(var.at(x, y)[c]);
        z2 += z * z;
        zSum += z;
        ++n;
      }
    }
  return {z2 / n, zSum / n};
}

}  // namespace

TEST(Ground, IsLambertianUnderAnEnvironmentAndASun) {
  // Radiance a L under an environment L (its lower half hidden by the ground itself), and
  // a E cos(theta) / pi under a sun, which next-event estimation gives exactly.
  const Rgb a(0.7f, 0.5f, 0.3f);
  Scene sc = groundScene(a, 16, 64);
  LightSpec env;
  env.type = LightSpec::Type::Environment;
  env.color = Rgb(1.0f, 2.0f, 0.5f);
  sc.lights = {env};
  RenderOptions o;
  o.threads = 2;
  Film var;
  o.variance = &var;
  const Film img = renderSurfaces(sc.renderSpec(), {}, o);
  double sum[3] = {0, 0, 0}, sumVar[3] = {0, 0, 0};
  for (size_t i = 0; i < img.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) sum[c] += img.pixels[i][c], sumVar[c] += var.pixels[i][c];
  const double n = double(img.pixels.size());
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(sum[c] / n, a[c] * env.color[c], 4 * std::sqrt(sumVar[c]) / n + 1e-6) << "channel " << c;

  LightSpec sun;
  sun.direction = Eigen::Vector3d(0.4, -0.3, 0.8).normalized();
  sun.color = Rgb(2.0f, 1.0f, 0.5f);
  sc.lights = {sun};
  const Film lit = renderSurfaces(sc.renderSpec(), {}, o);
  for (const Rgb& p : lit.pixels)
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(p[c], a[c] * sun.color[c] * sun.direction.z() / M_PI, 1e-5);
}

TEST(SphereLight, DiffuseGroundUnderSpheresIsTheClosedForm) {
  // Irradiance from a sphere of radiance L and angular radius alpha wholly above the horizon:
  // E = pi L sin^2(alpha) cos(theta_c), so the ground's radiance is a L sin^2(alpha) cos(theta_c)
  // per pixel. A small far sphere is found almost only by light sampling, a large near one by
  // the BRDF's samples as well: the MIS weights must add up to one for both.
  const Rgb a(0.8f, 0.6f, 0.4f);
  Scene sc = groundScene(a, 16, 64);
  LightSpec small, large;
  small.type = large.type = LightSpec::Type::Sphere;
  small.position = Eigen::Vector3d(40, 10, 60);
  small.radius = 2;
  small.color = Rgb(300, 200, 100);
  large.position = Eigen::Vector3d(0, 60, 40);  // out of the camera's view, half-angle up to 48 degrees
  large.radius = 30;
  large.color = Rgb(1.0f, 1.5f, 2.0f);
  // And a sphere 70 m away that subtends 0.008 degrees: 1 - cos(alpha) is 1e-8, below float's
  // resolution of 1, so its pdf and its samples must not be computed from cos(alpha).
  LightSpec far = small;
  far.position = Eigen::Vector3d(30e3, 20e3, 60e3);
  far.radius = 10;
  far.color = Rgb(4e7f, 3e7f, 2e7f);
  for (const std::vector<LightSpec>& lights : {std::vector<LightSpec>{small}, std::vector<LightSpec>{large},
                                               std::vector<LightSpec>{small, large}, std::vector<LightSpec>{far}}) {
    sc.lights = lights;
    RenderOptions o;
    o.threads = 2;
    Film var;
    o.variance = &var;
    const Film img = renderSurfaces(sc.renderSpec(), {}, o);
    const auto [z2, zMean] = zStats(img, var, [&](int x, int y) {
      const Eigen::Vector3d p = pixelOnPlane(sc, x, y);
      Eigen::Array3d want = Eigen::Array3d::Zero();
      for (const LightSpec& l : lights) {
        const Eigen::Vector3d toC = l.position - p;
        want += a.cast<double>() * l.color.cast<double>() * (l.radius * l.radius / toC.squaredNorm()) * toC.normalized().z();
      }
      return want;
    });
    // Each z is a t variable of 63 degrees of freedom (E z^2 = 63/61); 768 of them.
    EXPECT_GT(z2, 0.8) << lights.size() << " spheres, first of radius " << lights[0].radius;
    EXPECT_LT(z2, 1.3) << lights.size() << " spheres, first of radius " << lights[0].radius;
    EXPECT_LT(std::abs(zMean), 4 / std::sqrt(768.0)) << lights.size() << " spheres, first of radius " << lights[0].radius;
  }
}
