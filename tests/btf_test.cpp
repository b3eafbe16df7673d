// BTF capture (scene/btf.h): the dome's directions, the layout of the tile, values against
// closed forms (a Lambertian ground; single scattering in an isotropic slab, Chandrasekhar's
// solution), the texels' orientation, and an interrupted capture that resumes to the same
// values.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <unistd.h>

#include "core/error.h"
#include "scene/btf.h"
#include "scene/fiber_object.h"

using namespace knit;
namespace fs = std::filesystem;

namespace {
double thetaOf(const Eigen::Vector3d& w) { return std::acos(std::clamp(w.z(), -1.0, 1.0)) * 180 / M_PI; }

// A capture setup around a given medium: suns along `dirs`, a 6 x 4 texel tile of 1.2 x 0.8 mm
// at the origin.
struct Capture {
  BtfSpec spec;
  BtfLayout layout;
  Scene scene;
};
Capture makeCapture(const std::vector<Eigen::Vector3d>& dirs, int spp, PhaseKind phase, int maxDepth) {
  Capture s;
  s.spec.directions = dirs;
  s.spec.directionSet = "fibonacci";
  s.spec.spp = spp;
  s.layout.nx = 6;
  s.layout.ny = 4;
  s.layout.texelX = s.layout.texelY = 0.2;
  s.layout.origin = Eigen::Vector2d(0, 0);
  s.layout.zTop = 0.6;
  s.scene.object.phaseFunction = phase;
  s.scene.object.albedo = Rgb::Constant(0.7f);
  s.scene.object.isotropicExtinction = phase == PhaseKind::Isotropic;
  s.scene.integrator.spp = spp;
  s.scene.integrator.seed = 5;
  s.scene.integrator.maxDepth = maxDepth;
  for (const auto& d : dirs) {
    LightSpec l;
    l.type = LightSpec::Type::Sun;
    l.direction = d;
    l.color = Rgb::Ones();
    s.scene.lights.push_back(l);
  }
  return s;
}

fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("knit_btf_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(BtfDirections, Ubo2014IsTheBonnDomesTenRings) {
  const auto d = ubo2014Directions();
  ASSERT_EQ(d.size(), 151u);
  std::map<long, int> ring;  // inclination in 1/10 degree -> count
  for (const auto& w : d) {
    EXPECT_NEAR(w.norm(), 1, 1e-12);
    ring[std::lround(thetaOf(w) * 10)]++;
  }
  const std::map<long, int> expected = {{0, 1},    {110, 6},  {235, 12}, {300, 12}, {375, 12},
                                        {450, 18}, {525, 18}, {600, 24}, {675, 24}, {750, 24}};
  EXPECT_EQ(ring, expected);
  EXPECT_NEAR(d[0].z(), 1, 1e-12);
  // The 11 degree ring starts at an azimuth of 15 degrees, the 52.5 degree ring at 7.5.
  EXPECT_NEAR(std::atan2(d[1].y(), d[1].x()) * 180 / M_PI, 15, 1e-9);
  EXPECT_NEAR(std::atan2(d[1 + 6 + 12 + 12 + 12 + 18].y(), d[1 + 6 + 12 + 12 + 12 + 18].x()) * 180 / M_PI, 7.5, 1e-9);
}

TEST(BtfDirections, FibonacciCellsShareTheCapEqually) {
  const int n = 400;
  const auto d = fibonacciDirections(n, 60);
  ASSERT_EQ(int(d.size()), n);
  // Equal area: the fraction of directions above any inclination is the fraction of the
  // cap's area (1 - cos t) / (1 - cos 60) there, to within one cell.
  for (double t : {15.0, 30.0, 45.0}) {
    int inside = 0;
    for (const auto& w : d) inside += thetaOf(w) <= t;
    const double area = (1 - std::cos(t * M_PI / 180)) / (1 - std::cos(M_PI / 3));
    EXPECT_NEAR(inside, area * n, 1.0) << t;
  }
  // Spread in azimuth: the mean direction lies on the axis.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& w : d) {
    EXPECT_LE(thetaOf(w), 60 + 1e-9);
    mean += w / n;
  }
  EXPECT_LT(mean.head<2>().norm(), 0.01);
}

TEST(BtfValues, ALambertianGroundIsCosineOverPiForEveryPairAndTexel) {
  // No fibers: every camera ray meets the ground, and each sun's next-event estimate is the
  // Lambertian BRDF a / pi times cos(theta_i), exactly; paths that go on leave to black.
  const auto dirs = ubo2014Directions();
  std::vector<Eigen::Vector3d> some = {dirs[0], dirs[3], dirs[40], dirs[100], dirs[150]};
  Capture s = makeCapture(some, 2, PhaseKind::FiberMicroflake, 64);
  s.scene.ground.enabled = true;
  s.scene.ground.heightMm = -1;
  s.scene.ground.albedo = Rgb(0.2f, 0.5f, 0.8f);
  const FiberVolume empty = FiberVolume::uniformBox(0.1, Eigen::Vector3f(50, 50, 0), Eigen::Vector3f(50.3f, 50.3f, 0.3f), 0.f,
                                                    Eigen::Vector3f::UnitX());
  RenderOptions ro;
  ro.threads = 2;
  for (int v = 0; v < int(some.size()); ++v) {
    const std::vector<Rgb> out = renderBtfView(s.scene.renderSpec(), empty, btfView(s.spec, s.layout, v), ro);
    ASSERT_EQ(out.size(), some.size() * 24);
    for (int l = 0; l < int(some.size()); ++l)
      for (int t = 0; t < 24; ++t)
        for (int c = 0; c < 3; ++c)
          ASSERT_NEAR(out[l * 24 + t][c], s.scene.ground.albedo[c] * some[l].z() / M_PI, 1e-6) << "view " << v << " light " << l;
  }
}

TEST(BtfValues, SingleScatteringInAnIsotropicSlabIsChandrasekharsSolution) {
  // A slab of optical depth tau with isotropic scattering, single scattering only: the
  // radiance toward mu per unit irradiance from mu0 is
  //   a / (4 pi) mu0 / (mu0 + mu) (1 - exp(-tau (1 / mu0 + 1 / mu)))
  // (Chandrasekhar 1960, Sec. 1.5; the BTF's cosine is in mu0). Each pair's tile mean is
  // checked against it within 4.5 standard errors.
  const std::vector<Eigen::Vector3d> dirs = fibonacciDirections(7, 70);
  Capture s = makeCapture(dirs, 128, PhaseKind::Isotropic, 1);
  const double h = 0.05, thickness = 0.5;
  const float rho = 0.01f;
  const FiberVolume slab = FiberVolume::uniformBox(h, Eigen::Vector3f(-15, -15, -float(thickness)), Eigen::Vector3f(16, 16, 0),
                                                   rho, Eigen::Vector3f::UnitX());
  // The voxel centres' span: the slab's optical depth as the medium holds it.
  const double L = std::round(thickness / h + 1) * h;
  const double sigmaT = fiberExtinctionScale(s.scene.object.yarn, 1.0) * rho * meanProjectedArea(s.scene.object.material());
  const double tau = sigmaT * L, a = 0.7;
  ASSERT_GT(tau, 0.2);
  ASSERT_LT(tau, 2.0);
  RenderOptions ro;
  ro.threads = 2;
  int checked = 0;
  for (int v = 0; v < int(dirs.size()); ++v) {
    std::vector<Rgb> var;
    const std::vector<Rgb> out = renderBtfView(s.scene.renderSpec(), slab, btfView(s.spec, s.layout, v), ro, &var);
    const double mu = dirs[v].z();
    for (int l = 0; l < int(dirs.size()); ++l) {
      const double mu0 = dirs[l].z();
      const double expected = a / (4 * M_PI) * mu0 / (mu0 + mu) * (1 - std::exp(-tau * (1 / mu0 + 1 / mu)));
      double mean = 0, v2 = 0;
      for (int t = 0; t < 24; ++t) {
        mean += out[l * 24 + t][0] / 24.0;
        v2 += var[l * 24 + t][0] / (24.0 * 24.0);
      }
      EXPECT_NEAR(mean, expected, 4.5 * std::sqrt(v2)) << "view " << v << " light " << l << " (mu " << mu << ", mu0 " << mu0 << ")";
      EXPECT_LT(std::sqrt(v2), 0.05 * expected) << "too few samples to test against";
      ++checked;
    }
  }
  EXPECT_EQ(checked, 49);
}

TEST(BtfValues, RowZeroIsTheTilesTopAndColumnZeroItsLeft) {
  // A block of medium over the tile's upper right quarter only: seen from above, lit from
  // above, only the texels of the first rows and the last columns return light.
  Capture s = makeCapture({Eigen::Vector3d::UnitZ()}, 32, PhaseKind::Isotropic, 4);
  const FiberVolume block = FiberVolume::uniformBox(0.05, Eigen::Vector3f(0.65f, 0.45f, -0.4f), Eigen::Vector3f(3, 3, 0), 0.2f,
                                                    Eigen::Vector3f::UnitX());
  RenderOptions ro;
  ro.threads = 2;
  const std::vector<Rgb> out = renderBtfView(s.scene.renderSpec(), block, btfView(s.spec, s.layout, 0), ro);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) {
      const bool inside = y < 2 && x >= 3;  // y in [0.4, 0.8] mm is rows 0-1; x in [0.6, 1.2] mm columns 3-5
      if (inside) EXPECT_GT(out[y * 6 + x][0], 0.01f) << x << "," << y;
      else EXPECT_EQ(out[y * 6 + x][0], 0.f) << x << "," << y;
    }
}

TEST(BtfValues, TheTopViewOfAKnitTileIsWhatARenderFromFarAboveSees) {
  // The capture's per-light estimator against the renderer's own camera on a real fiber
  // medium: the tile seen from straight above under a sun from straight above, by
  // renderBtfView, and by renderScene through a camera 2 m above the tile whose image covers
  // it, each pixel one texel. Tile means agree within 4 standard errors, and texel by texel
  // the two images correlate.
  BtfSpec spec;
  spec.scene = loadScene("data/tiny.json");
  spec.directions = {Eigen::Vector3d::UnitZ(), fibonacciDirections(3, 60)[2]};
  spec.texels = 8;
  spec.spp = 48;
  const BtfLayout L = btfLayout(spec);
  const Scene scene = btfScene(spec, L);
  const FiberVolume volume = buildFiberVolume(scene);
  RenderOptions ro;
  ro.threads = 2;
  std::vector<Rgb> var;
  const std::vector<Rgb> btf = renderBtfView(scene.renderSpec(), volume, btfView(spec, L, 0), ro, &var);

  Scene top = scene;
  const Eigen::Vector2d c = L.origin + 0.5 * Eigen::Vector2d(L.nx * L.texelX, L.ny * L.texelY);
  top.camera.position = Eigen::Vector3d(c.x(), c.y(), 2000);
  top.camera.target = Eigen::Vector3d(c.x(), c.y(), 0);
  top.camera.width = L.nx;
  top.camera.height = L.ny;
  top.camera.fovDeg = 2 * std::atan(0.5 * L.ny * L.texelY / 2000) * 180 / M_PI;
  top.lights = {scene.lights[0]};
  top.integrator.spp = 192;
  top.integrator.seed = 11;
  Film variance;
  ro.variance = &variance;
  const Film film = renderScene(top.renderSpec(), volume, ro);
  const int n = L.nx * L.ny;
  double a = 0, va = 0, b = 0, vb = 0, ab = 0, aa = 0, bb = 0;
  for (int t = 0; t < n; ++t) {
    const double x = btf[t][0], y = film.pixels[t][0];  // light 0, texel t; pixel t
    a += x / n;
    b += y / n;
    va += var[t][0] / (double(n) * n);
    vb += variance.pixels[t][0] / (double(n) * n);
    ab += x * y;
    aa += x * x;
    bb += y * y;
  }
  EXPECT_NEAR(a, b, 4 * std::sqrt(va + vb)) << "capture " << a << ", render " << b;
  const double corr = (ab / n - a * b) / std::sqrt((aa / n - a * a) * (bb / n - b * b));
  EXPECT_GT(corr, 0.5) << "texel by texel";
}

TEST(BtfCapture, AnInterruptedCaptureResumesToTheSameValues) {
  const std::vector<Eigen::Vector3d> dirs = fibonacciDirections(5, 60);
  Capture s = makeCapture(dirs, 4, PhaseKind::FiberMicroflake, 8);
  s.spec.hash = 42;
  const FiberVolume slab = FiberVolume::uniformBox(0.05, Eigen::Vector3f(-5, -5, -0.3f), Eigen::Vector3f(6, 6, 0), 0.01f,
                                                   Eigen::Vector3f(1, 1, 0).normalized());
  BtfCaptureOptions plain;
  plain.threads = 2;
  const Btf whole = captureBtf(s.spec, s.layout, s.scene, slab, plain);

  const fs::path parts = tempDir("resume") / "btf.npy.parts";
  BtfCaptureOptions first = plain;
  first.partsDir = parts;
  first.progress = [](const std::string&, double f) { return f < 0.4 - 1e-9; };  // stops after 2 of 5 views
  EXPECT_THROW(captureBtf(s.spec, s.layout, s.scene, slab, first), Cancelled);
  int kept = 0;
  for (const auto& e : fs::directory_iterator(parts)) kept += e.path().extension() == ".bin";
  EXPECT_EQ(kept, 2);

  BtfCaptureOptions second = plain;
  second.partsDir = parts;
  BtfCaptureStats st;
  const Btf resumed = captureBtf(s.spec, s.layout, s.scene, slab, second, &st);
  EXPECT_EQ(st.viewsResumed, 2);
  EXPECT_EQ(resumed.values, whole.values);
  EXPECT_EQ(resumed.variance, whole.variance);

  // Views of another capture are refused, not mixed in.
  s.spec.hash = 43;
  EXPECT_THROW(captureBtf(s.spec, s.layout, s.scene, slab, second), InputError);
  fs::remove_all(parts.parent_path());
}

TEST(BtfSpecFile, LayoutAndErrors) {
  const fs::path dir = tempDir("spec");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  };
  write("seed.json", R"({"camera": {"position": [0, 0, 50], "target": [0, 0, 0]}, "lights": [{"type": "sun", "direction": [0, 0, 1]}],
    "objects": [{"type": "knit_patch", "pattern": "seed", "stitch_width_mm": 3.0, "stitch_height_mm": 2.5,
                 "stripes": [{"rows": 3, "albedo": [0.8, 0.1, 0.1]}, {"rows": 1, "albedo": [0.1, 0.1, 0.8]}]},
                {"type": "ground", "height_mm": -2}]})");
  const BtfSpec spec = loadBtfSpec(write("a.json", R"({"scene": "seed.json", "texels": 20, "spp": 2})"));
  EXPECT_EQ(spec.directions.size(), 151u);
  const BtfLayout L = btfLayout(spec);
  // Seed stitch repeats over 2 x 2 stitches; stripes of 3 + 1 rows make the tile lcm(2, 4) = 4 rows.
  EXPECT_EQ(L.tileCols, 2);
  EXPECT_EQ(L.tileRows, 4);
  EXPECT_EQ(L.ny, 20);  // the longer side: 4 x 2.5 mm up against 2 x 3 mm across
  EXPECT_EQ(L.nx, 12);
  EXPECT_NEAR(L.texelX * L.nx, 6.0, 1e-12);
  EXPECT_NEAR(L.texelY * L.ny, 10.0, 1e-12);
  EXPECT_NEAR(L.marginMm, (2 * 2 + L.zTop) * std::tan(75 * M_PI / 180), 1e-9);
  const Scene sc = btfScene(spec, L);
  EXPECT_EQ(sc.object.cols, (2 * L.repeatsX + 1) * 2);
  EXPECT_GE(L.repeatsX * 6.0, L.marginMm);
  EXPECT_GE(L.repeatsY * 10.0, L.marginMm);
  EXPECT_EQ(sc.lights.size(), 151u);
  EXPECT_NEAR(sc.object.voxelSizeMm, 0.5, 1e-12);

  auto message = [&](const std::string& text) {
    try {
      loadBtfSpec(write("bad.json", text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"scene": "seed.json", "texel": 20})").find("/texel"), std::string::npos);
  EXPECT_NE(message(R"({"scene": "seed.json", "directions": "ubo2003"})").find("/directions"), std::string::npos);
  EXPECT_NE(message(R"({"scene": "seed.json", "directions": {"fibonacci": 0}})").find("/directions/fibonacci"), std::string::npos);
  EXPECT_NE(message(R"({"scene": "none.json"})").find("/scene"), std::string::npos);
  EXPECT_NE(message(R"({"texels": 8})").find("/scene"), std::string::npos);
  write("yarn.json", R"({"lights": [{"type": "sun", "direction": [0, 0, 1]}], "objects": [{"type": "straight_yarn"}]})");
  EXPECT_NE(message(R"({"scene": "yarn.json"})").find("expected a knit_patch"), std::string::npos);
  fs::remove_all(dir);
}
