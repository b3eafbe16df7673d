// The whole forward path on a tiny scene: pattern -> fibers -> voxels -> image.
#include <gtest/gtest.h>

#include "analysis/periodicity.h"
#include "render/integrator.h"
#include "render/fiber_object.h"
#include "render/scene.h"

using namespace knit;

namespace {
struct Rendered {
  Scene scene;
  BuildStats stats;
  Film film1, film2;
};

const Rendered& tiny() {
  static Rendered r = [] {
    Rendered out;
    out.scene = loadScene("data/tiny.json");
    FiberVolume v = buildFiberVolume(out.scene, {}, &out.stats);
    RenderOptions o;
    o.threads = 1;
    out.film1 = renderScene(out.scene, v, o);
    o.threads = 2;
    out.film2 = renderScene(out.scene, v, o);
    return out;
  }();
  return r;
}

double meanLuminance(const Film& f, int x0, int y0, int x1, int y1) {
  double s = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) s += f.at(x, y).matrix().dot(Eigen::Vector3f(0.2126f, 0.7152f, 0.0722f));
  return s / ((x1 - x0) * (y1 - y0));
}
}  // namespace

TEST(EndToEnd, SameSeedSameImageWithOneOrTwoThreads) {
  const Rendered& r = tiny();
  ASSERT_EQ(r.film1.pixels.size(), r.film2.pixels.size());
  for (size_t i = 0; i < r.film1.pixels.size(); ++i)
    ASSERT_TRUE((r.film1.pixels[i] == r.film2.pixels[i]).all()) << "pixel " << i;
}

TEST(EndToEnd, PatchIsLitAndBrighterThanTheBackground) {
  const Film& f = tiny().film1;
  double patch = meanLuminance(f, 16, 24, 48, 40);   // the patch covers rows ~16..48
  double background = meanLuminance(f, 0, 0, 64, 8); // above the patch: dark ground
  EXPECT_GT(patch, 0.05);
  EXPECT_GT(patch, 2.0 * background);
}

TEST(EndToEnd, WalePitchInTheImageEqualsTheStitchWidth) {
  // The V columns of stockinette repeat every stitch width: measured from the image's
  // column profile, in pixels, against stitch_width / pixel footprint.
  const Rendered& r = tiny();
  const Film& f = r.film1;
  // Luminance of the patch's interior columns (the patch spans x = 3..61 px).
  const int x0 = 8, x1 = 56;
  GrayImage g;
  g.width = x1 - x0;
  g.height = f.height;
  for (int y = 0; y < f.height; ++y)
    for (int x = x0; x < x1; ++x) g.pixels.push_back(f.at(x, y).matrix().dot(Eigen::Vector3f(0.2126f, 0.7152f, 0.0722f)));
  const CameraSpec& c = r.scene.camera;
  double pxPerMm = c.height / (2 * c.position.z() * std::tan(c.fovDeg * M_PI / 360));
  double expected = r.scene.object.stitchWidthMm * pxPerMm;
  double measured = dominantPeriod(g, 0, 0.6 * expected, 1.6 * expected, 20, 44);
  EXPECT_NEAR(measured, expected, 0.05 * expected);
}

TEST(EndToEnd, VoxelsHoldTheFibersVolume) {
  const BuildStats& s = tiny().stats;
  EXPECT_EQ(s.rows, 4);
  EXPECT_EQ(s.cols, 6);
  EXPECT_EQ(s.fibers - s.flyaways, size_t(4 * 3 * 20));  // raw fibers: rows x plies x fibers per ply
  EXPECT_GT(s.flyaways, 0u);
  EXPECT_GT(s.fiberVolumeMm3, 0);
}
