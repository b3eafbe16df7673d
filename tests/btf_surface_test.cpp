// The BTF surface (scene/btf_surface.h): its light transport against closed forms with an
// analytic BTF (a Lambertian plane, a*cos(theta_i)/pi, under a sun, an environment and a sphere
// light), its texel layout, its shadow on the ground, the level of detail by pixel footprint,
// and the committed stockinette model (models/btf) against the volume it was captured from.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "camera_fixtures.h"
#include "core/error.h"
#include "neural/neural_btf.h"
#include "scene/btf_surface.h"
#include "scene/fiber_object.h"
#include "render/integrator.h"
#include "scene/scene.h"
#include "stitch/pattern.h"

using namespace knit;

namespace {

const Eigen::Array3f kAlbedo(0.8f, 0.6f, 0.4f);

/// An analytic BTF: a Lambertian plane of albedo kAlbedo, L_o / E = a cos(theta_i) / pi.
BtfSurface lambertian(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  BtfSurface s;
  s.lo = lo;
  s.hi = hi;
  s.tileOrigin = lo;
  s.nx = 4;
  s.ny = 3;
  s.texelX = 1;
  s.texelY = 1;
  s.evaluate = [](const std::vector<BtfQuery>& q, std::vector<Rgb>& out) {
    out.resize(q.size());
    for (size_t i = 0; i < q.size(); ++i) out[i] = kAlbedo * float(std::max(0.f, q[i].light.z()) / M_PI);
  };
  return s;
}

/// A camera straight down on (cx, cy) from height h.
Scene topDown(double cx, double cy, double h, double fovDeg, int res, int spp) {
  Scene s;
  s.camera.position = Eigen::Vector3d(cx, cy, h);
  s.camera.target = Eigen::Vector3d(cx, cy, 0);
  s.camera.up = Eigen::Vector3d(0, 1, 0);
  s.camera.fovDeg = fovDeg;
  s.camera.width = s.camera.height = res;
  s.integrator.spp = spp;
  s.integrator.seed = 5;
  return s;
}

}  // namespace

TEST(BtfSurface, LambertianBtfGivesTheClosedFormUnderASunAnEnvironmentAndASphere) {
  Scene s = topDown(20, 16, 200, 8, 24, 64);
  LightSpec sun;
  sun.direction = Eigen::Vector3d(0.3, -0.2, 0.93).normalized();
  sun.color = Rgb(1.0f, 0.5f, 0.25f);
  LightSpec env;
  env.type = LightSpec::Type::Environment;
  env.color = Rgb(0.2f, 0.2f, 0.3f);
  LightSpec sphere;
  sphere.type = LightSpec::Type::Sphere;
  sphere.position = Eigen::Vector3d(50, 16, 40);
  sphere.radius = 5;
  sphere.color = Rgb(10, 8, 6);
  s.lights = {sun, env, sphere};
  const BtfSurface surf = lambertian({0, 0}, {40, 32});
  RenderOptions ro;
  ro.threads = 2;
  Film var;
  ro.variance = &var;
  const Film img = renderSurfaces(s.renderSpec(), {&surf}, ro);
  // Irradiance: E cos(theta) from the sun, pi L from the environment's hemisphere, and
  // pi L sin^2(alpha) cos(theta_c) from a sphere of half-angle alpha wholly above the horizon.
  double z2 = 0, zSum = 0;
  int n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Eigen::Vector3d p = pixelOnPlane(s, x, y);
      ASSERT_TRUE(p.x() > 0 && p.x() < 40 && p.y() > 0 && p.y() < 32);
      const Eigen::Vector3d toC = sphere.position - p;
      const double sin2 = sphere.radius * sphere.radius / toC.squaredNorm(), cosC = toC.normalized().z();
      const Eigen::Array3d E = sun.color.cast<double>() * sun.direction.z() + M_PI * env.color.cast<double>() +
                               M_PI * sin2 * cosC * sphere.color.cast<double>();
      const Eigen::Array3d want = kAlbedo.cast<double>() / M_PI * E;
      for (int c = 0; c < 3; ++c) {
        const double z = (img.at(x, y)[c] - want[c]) / std::sqrt(var.at(x, y)[c]);
        z2 += z * z;
        zSum += z;
        ++n;
      }
    }
  // Each z is a t variable of 63 degrees of freedom (E z^2 = 63/61).
  EXPECT_GT(z2 / n, 0.85);
  EXPECT_LT(z2 / n, 1.25);
  EXPECT_LT(std::abs(zSum / n), 4 / std::sqrt(double(n)));
}

TEST(BtfSurface, RendersTheSameForAnyThreadCount) {
  Scene s = topDown(20, 16, 150, 20, 20, 8);
  LightSpec env;
  env.type = LightSpec::Type::Environment;
  s.lights = {env};
  s.ground.enabled = true;
  const BtfSurface surf = lambertian({0, 0}, {40, 32});
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const Film a = renderSurfaces(s.renderSpec(), {&surf}, one), b = renderSurfaces(s.renderSpec(), {&surf}, two);
  for (size_t i = 0; i < a.pixels.size(); ++i) ASSERT_TRUE((a.pixels[i] == b.pixels[i]).all()) << "pixel " << i;
}

TEST(BtfSurface, ADecodersErrorAndACancelReachTheCaller) {
  // The render's threads are TBB's: an exception thrown by a BTF decoder on one of them must
  // come out of renderSurfaces as itself, and a progress callback that asks to stop must end
  // the render with Cancelled, the callback being called from the calling thread only.
  Scene s = topDown(20, 16, 150, 20, 48, 8);
  LightSpec sun;
  s.lights = {sun};
  BtfSurface failing = lambertian({0, 0}, {40, 32});
  std::atomic<int> calls{0};
  failing.evaluate = [&](const std::vector<BtfQuery>& q, std::vector<Rgb>& out) {
    if (++calls == 3) throw std::runtime_error("decoder: out of memory");
    out.assign(q.size(), Rgb::Zero());
  };
  RenderOptions ro;
  ro.threads = 2;
  try {
    renderSurfaces(s.renderSpec(), {&failing}, ro);
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "decoder: out of memory");
  }
  // The decoder holds every tile until the watcher has asked to stop (at most 10 s), so that the
  // stop comes while tiles are left: one asked for once all are done keeps the finished image.
  BtfSurface surf = lambertian({0, 0}, {40, 32});
  std::atomic<bool> asked{false};
  const auto decode = surf.evaluate;
  surf.evaluate = [&asked, decode](const std::vector<BtfQuery>& q, std::vector<Rgb>& out) {
    for (int i = 0; i < 10000 && !asked; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    decode(q, out);
  };
  const std::thread::id caller = std::this_thread::get_id();
  int progressCalls = 0;
  bool otherThread = false;
  ro.progress = [&](const std::string& stage, double) {
    otherThread = otherThread || std::this_thread::get_id() != caller;
    EXPECT_EQ(stage, "render");
    asked = true;
    return ++progressCalls < 1;
  };
  EXPECT_THROW(renderSurfaces(s.renderSpec(), {&surf}, ro), Cancelled);
  EXPECT_GE(progressCalls, 1);
  EXPECT_FALSE(otherThread);
}

TEST(BtfSurface, NonFiniteSamplesAreLeftOutOfTheMeanAndCounted) {
  // Under a sun alone every sample of the Lambertian BTF is the closed form a E cos(theta) / pi
  // exactly; one texel of the tile gives NaN. Pixels of 1.17 mm over texels of 1 mm: every pixel
  // has finite samples, and its mean over them must be the closed form, not darkened by the
  // samples left out; the count must be the number of NaN values the BTF gave.
  Scene s = topDown(20, 16, 200, 8, 24, 16);
  LightSpec sun;
  sun.direction = Eigen::Vector3d(0.3, -0.2, 0.93).normalized();
  sun.color = Rgb(1.0f, 0.5f, 0.25f);
  s.lights = {sun};
  BtfSurface surf = lambertian({0, 0}, {40, 32});
  auto nanGiven = std::make_shared<std::atomic<uint64_t>>(0);
  surf.evaluate = [nanGiven](const std::vector<BtfQuery>& q, std::vector<Rgb>& out) {
    out.resize(q.size());
    for (size_t i = 0; i < q.size(); ++i) {
      out[i] = kAlbedo * float(std::max(0.f, q[i].light.z()) / M_PI);
      if (q[i].texel == 5) {
        out[i] = Rgb::Constant(std::nanf(""));
        ++*nanGiven;
      }
    }
  };
  RenderOptions ro;
  ro.threads = 2;
  RenderStats stats;
  const Film img = renderSurfaces(s.renderSpec(), {&surf}, ro, &stats);
  const Eigen::Array3d want = kAlbedo.cast<double>() / M_PI * sun.color.cast<double>() * sun.direction.z();
  EXPECT_GT(stats.nonFinite, stats.paths / 40);
  EXPECT_LT(stats.nonFinite, stats.paths / 4);
  EXPECT_EQ(stats.nonFinite, nanGiven->load());
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(img.at(x, y)[c], want[c], 1e-5 * want[c]) << "pixel " << x << ", " << y;
}

TEST(BtfSurface, TexelsFollowTheCapturesLayoutAndRepeat) {
  BtfSurface s = lambertian({10, 20}, {50, 50});
  // 4 x 3 texels of 1 mm from (10, 20): row 0 is the tile's top row (largest y), as a capture stores it.
  EXPECT_EQ(s.texelAt(10.5, 22.5), 0);       // top left
  EXPECT_EQ(s.texelAt(13.5, 22.5), 3);       // top right
  EXPECT_EQ(s.texelAt(10.5, 20.5), 2 * 4);   // bottom left
  EXPECT_EQ(s.texelAt(14.5, 20.5), 2 * 4);   // the next tile across
  EXPECT_EQ(s.texelAt(11.5, 23.5), 2 * 4 + 1);  // the next tile up
  EXPECT_EQ(s.texelAt(9.5, 19.5), 3);        // below and left of the origin: the tiles go on
}

TEST(BtfSurface, IsOpaqueToTheSunOnTheGroundAndHidesIt) {
  // The sun at 45 degrees from +x: ground points within 3 mm of the surface's -x edge (the
  // ground is 3 mm down) see the sun through the surface's rectangle.
  Scene s = topDown(-5, 16, 100, 10, 32, 4);
  LightSpec sun;
  sun.direction = Eigen::Vector3d(1, 0, 1).normalized();
  s.lights = {sun};
  s.ground.enabled = true;
  s.ground.heightMm = -3;
  s.ground.albedo = Rgb(0.5f, 0.5f, 0.5f);
  const BtfSurface surf = lambertian({0, 0}, {40, 32});
  RenderOptions ro;
  const Film img = renderSurfaces(s.renderSpec(), {&surf}, ro);
  int lit = 0, shadowed = 0, onSurface = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Eigen::Vector3d p = pixelOnPlane(s, x, y);
      // Where the camera ray meets the ground (a little beyond p, toward -z).
      const Eigen::Vector3d g = s.camera.position + (p - s.camera.position) * ((s.camera.position.z() + 3) / s.camera.position.z());
      const float v = img.at(x, y)[0];
      if (p.x() > 0.5) {
        EXPECT_NEAR(v, kAlbedo[0] * sun.direction.z() / M_PI, 1e-5) << "surface pixel " << x << "," << y;
        ++onSurface;
      } else if (p.x() < 0 && g.x() > -2.5 && g.x() < -0.5) {
        EXPECT_EQ(v, 0.f) << "ground pixel in the surface's shadow " << x << "," << y;
        ++shadowed;
      } else if (g.x() < -3.5) {
        EXPECT_NEAR(v, 0.5 * sun.direction.z() / M_PI, 1e-5) << "lit ground pixel " << x << "," << y;
        ++lit;
      }
    }
  EXPECT_GT(lit, 50);
  EXPECT_GT(shadowed, 20);
  EXPECT_GT(onSurface, 50);
}

TEST(BtfSurface, LevelOfDetailFollowsThePixelFootprint) {
  Scene s = topDown(20, 16, 100, 30, 100, 1);
  s.object.cols = 10;
  s.object.rows = 10;
  s.object.stitchWidthMm = 4;
  s.object.stitchHeightMm = 3.2;
  s.object.btf.model = "model";
  s.object.repeat = namedPattern("stockinette");
  const double footprint = 100 * 2 * std::tan(15 * M_PI / 180) / 100;  // the foot of the camera is the nearest point
  LevelOfDetail lod = chooseLevelOfDetail(s, 0.2, 0.25);
  EXPECT_TRUE(lod.visible);
  EXPECT_NEAR(lod.footprintMm, footprint, 1e-9);
  EXPECT_NEAR(lod.repeatMm, 3.2, 1e-12);
  EXPECT_TRUE(lod.surface);  // 0.536 mm covers more than a 0.25 mm texel
  s.camera.position.z() = 30;  // 0.16 mm: closer than a texel
  EXPECT_FALSE(chooseLevelOfDetail(s, 0.2, 0.25).surface);
  s.object.btf.switchTexels = 0.5;
  EXPECT_TRUE(chooseLevelOfDetail(s, 0.2, 0.25).surface);
  s.object.btf.mode = FiberObject::BtfLod::Mode::Volume;
  EXPECT_FALSE(chooseLevelOfDetail(s, 0.2, 0.25).surface);
  s.object.btf.mode = FiberObject::BtfLod::Mode::Surface;
  s.camera.position.z() = 1000;
  EXPECT_TRUE(chooseLevelOfDetail(s, 0.2, 0.25).surface);
  // An oblique view: the nearest point seen is nearer than the target.
  s.object.btf.mode = FiberObject::BtfLod::Mode::Auto;
  s.camera.position = Eigen::Vector3d(20, -40, 60);
  lod = chooseLevelOfDetail(s, 0.2, 0.25);
  EXPECT_LT(lod.distanceMm, (s.camera.target - s.camera.position).norm());
  // Looking away from the patch: out of view, the surface (nothing to build).
  s.camera.target = Eigen::Vector3d(20, -80, 60);
  lod = chooseLevelOfDetail(s, 0.2, 0.25);
  EXPECT_FALSE(lod.visible);
  EXPECT_TRUE(lod.surface);
}

TEST(BtfSurface, ModelTileMustBeThePatchsRepeat) {
  Scene s = loadScene(std::string(SCENES_DIR) + "/btf_lod.json");
  auto model = std::make_shared<const NeuralBtf>(s.object.btf.model, 1);
  const BtfSurface ok = btfSurfaceFor(s, model);
  EXPECT_NEAR(ok.hi.x(), s.object.cols * s.object.stitchWidthMm, 1e-9);
  EXPECT_NEAR(ok.nx * ok.texelX, s.object.stitchWidthMm, 1e-6);
  s.object.stitchWidthMm = 4.0;
  try {
    btfSurfaceFor(s, model);
    FAIL() << "a tile of other stitches was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/objects/0/btf/model"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("the BTF's tile is 3.600 x 2.900 mm"), std::string::npos) << e.what();
  }
  s.object.stitchWidthMm = 3.6;
  s.object.irregularity.stitchJitter = 0.1;
  EXPECT_THROW(btfSurfaceFor(s, model), InputError);
  // The btf_surface object takes the tile's stitch size.
  ASSERT_EQ(s.surfaces.size(), 1u);
  const BtfSurface side = btfSurfaceFor(s.surfaces[0], model);
  EXPECT_NEAR(side.lo.x(), 50, 1e-12);
  EXPECT_NEAR(side.hi.x() - side.lo.x(), 12 * 3.6, 1e-6);
  EXPECT_NEAR(side.hi.y() - side.lo.y(), 12 * 2.9, 1e-6);
}

TEST(BtfSurface, StockinetteModelMatchesTheVolumeItWasCapturedFrom) {
  // The material's own scene seen from 250 mm (a pixel covers about 3 texels): the surface of
  // the committed model against the volume at the capture's voxel size, over the pixels that
  // see the patch's middle.
  Scene s = loadScene(std::string(SCENES_DIR) + "/btf_lod.json");
  auto model = std::make_shared<const NeuralBtf>(s.object.btf.model, 1);
  const Eigen::Vector3d c = s.object.centre();
  s.camera.position = c + Eigen::Vector3d(0, -120, 220);
  s.camera.target = c;
  s.camera.fovDeg = 8;
  s.camera.width = s.camera.height = 40;
  s.integrator.spp = 48;
  s.surfaces.clear();
  s.object.voxelSizeMm = 0.223;
  const BtfSurface surf = btfSurfaceFor(s, model);
  RenderOptions ro;
  const Film a = renderSurfaces(s.renderSpec(), {&surf}, ro);
  const FiberVolume vol = buildFiberVolume(s);
  Film var;
  ro.variance = &var;
  const Film b = renderScene(s.renderSpec(), vol, ro);
  Eigen::Array3d ma = Eigen::Array3d::Zero(), mb = Eigen::Array3d::Zero(), vb = Eigen::Array3d::Zero();
  int n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const Eigen::Vector3d p = pixelOnPlane(s, x, y);
      if (p.x() < 6 || p.x() > c.x() * 2 - 6 || p.y() < 6 || p.y() > c.y() * 2 - 6) continue;
      ma += a.at(x, y).cast<double>();
      mb += b.at(x, y).cast<double>();
      vb += var.at(x, y).cast<double>();
      ++n;
    }
  ASSERT_GT(n, 400);
  for (int ch = 0; ch < 3; ++ch) {
    const double rel = ma[ch] / mb[ch] - 1, se = std::sqrt(vb[ch]) / mb[ch];
    // The model's error in the log domain is 0.018 (RMS); its bias over a tile is smaller.
    EXPECT_LT(std::abs(rel), 0.03 + 4 * se) << "channel " << ch << ": surface " << ma[ch] / n << ", volume " << mb[ch] / n;
  }
}
