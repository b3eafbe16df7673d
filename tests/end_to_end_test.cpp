// The whole forward path on a tiny scene: pattern -> fibers -> voxels -> image.
#include <gtest/gtest.h>

#include "analysis/periodicity.h"
#include "render/integrator.h"
#include "render/fiber_curves.h"
#include "scene/fiber_object.h"
#include "scene/scene.h"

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
    out.film1 = renderScene(out.scene.renderSpec(), v, o);
    o.threads = 2;
    out.film2 = renderScene(out.scene.renderSpec(), v, o);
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

TEST(EndToEnd, StraightYarnShowsItsPlyPitchAndThickness) {
  // A 3-ply yarn across the frame (the yarn photographs of Fig. 5.10): along the yarn the
  // image repeats every alpha_ply / n (each ply comes round once per pitch), and the bright
  // band across it is about one yarn diameter, 2 (R_ply + r_x), wide.
  Scene sc = loadScene("data/yarn_tiny.json");
  EXPECT_EQ(sc.warnings.size(), 1u);  // flyaway_count 0 is outside Table 5.B.1
  FiberVolume v = buildFiberVolume(sc);
  RenderOptions o;
  o.threads = 2;
  // 32 spp: at the scene's 8 the measured period spreads by 12% over seeds 1-5, at 32 by 5%.
  o.spp = 32;
  Film f = renderScene(sc.renderSpec(), v, o);
  const CameraSpec& c = sc.camera;
  const double pxPerMm = c.height / (2 * c.position.z() * std::tan(c.fovDeg * M_PI / 360));
  GrayImage g;
  g.width = f.width;
  g.height = f.height;
  for (const auto& p : f.pixels) g.pixels.push_back(p.matrix().dot(Eigen::Vector3f(0.2126f, 0.7152f, 0.0722f)));
  const YarnParams& y = sc.object.yarn;
  double expectedPeriod = y.plyPitch / y.plyCount * pxPerMm;
  double period = dominantPeriod(g, 0, 0.6 * expectedPeriod, 1.6 * expectedPeriod, 12, 20);
  EXPECT_NEAR(period, expectedPeriod, 0.08 * expectedPeriod);
  // The yarn's envelope: the rows in which some pixel stands out from the plain background
  // (by 5% of the peak contrast), i.e. where a ply crest passes somewhere along the yarn.
  std::vector<double> rows(f.height, 0);
  for (int yy = 0; yy < f.height; ++yy)
    for (int x = 0; x < f.width; ++x) rows[yy] = std::max(rows[yy], double(g.pixels[size_t(yy) * f.width + x]));
  double peak = *std::max_element(rows.begin(), rows.end()), bg = *std::min_element(rows.begin(), rows.end());
  int above = int(std::count_if(rows.begin(), rows.end(), [&](double r) { return r > bg + 0.05 * (peak - bg); }));
  double diameter = 2 * y.yarnRadius() * pxPerMm;
  EXPECT_NEAR(above, diameter, 0.2 * diameter);
}

TEST(EndToEnd, RowsOutsideTheViewAreNotBuilt) {
  // Level of detail: a camera on the bottom rows of a tall patch builds only the rows it
  // sees (with a stitch of margin) and voxelizes only around them.
  Scene sc = loadScene("data/tiny.json");
  sc.object.rows = 20;
  BuildStats all;
  buildFiberVolume(sc, {}, &all);
  EXPECT_GE(all.rowsCulled, 10);  // the view reaches y = 17.5 mm, row 6; a stitch of margin
  sc.camera.position.y() = 29;  // centred on the whole patch
  sc.camera.target.y() = 29;
  sc.camera.position.z() = 200;
  BuildStats whole;
  FiberVolume v = buildFiberVolume(sc, {}, &whole);
  EXPECT_EQ(whole.rowsCulled, 0);
  EXPECT_NEAR(v.totalVolume(), whole.fiberVolumeMm3, 0.02 * whole.fiberVolumeMm3);  // nothing clipped
  // Built a row at a time, with the blocks no later row reaches finalized after each: the
  // accumulators open at once are those of a few of the 20 rows (a row's loops reach into the
  // rows on either side of it).
  EXPECT_LT(double(v.peakOpenBlocks()), 0.25 * double(v.leafCount()));
}

TEST(EndToEnd, RelaxedPatchKeepsItsYarnApart) {
  // The scene key "relax": the rows that are built are relaxed first (with a row of margin),
  // and the build reports how far apart the yarn ended up.
  Scene sc = loadScene("data/tiny.json");
  EXPECT_FALSE(sc.object.relax);
  sc.object.relax = true;
  BuildStats st;
  FiberVolume v = buildFiberVolume(sc, {}, &st);
  ASSERT_TRUE(st.relaxed);
  // At contacts the yarn has the radius its gauge allows (no more than its own).
  const double r = st.relax.contactRadius;
  EXPECT_LE(r, sc.object.yarn.yarnRadius());
  EXPECT_GT(r, 0.5 * sc.object.yarn.yarnRadius());
  EXPECT_LT(st.relax.before.minDistance, 1.9 * r);
  EXPECT_GE(st.relax.after.minDistance, 1.9 * r);
  EXPECT_GT(st.yarnLengthMm, 0);
  EXPECT_NEAR(v.totalVolume(), st.fiberVolumeMm3, 0.05 * st.fiberVolumeMm3);
}

TEST(EndToEnd, CurveReferenceAgreesWithTheMedium) {
  // The same fibers as explicit curves: bit-identical with 1 and 2 threads, and the patch
  // as bright as the voxel medium's within 10% (the models differ by 5% at 256 spp, see
  // docs/PERFORMANCE.md), both brighter than the background below. The two are compared at
  // 64 spp: at the scene's 4 each patch mean carries 2-4% of noise.
  const Rendered& vox = tiny();
  Scene sc = loadScene("data/tiny.json");
  BuildStats st;
  FiberCurves curves = buildFiberCurves(sc, {}, &st);
  EXPECT_EQ(st.fibers, vox.stats.fibers);
  RenderOptions o;
  o.threads = 1;
  const Film a = renderCurves(sc.renderSpec(), curves, o);
  o.threads = 2;
  const Film b = renderCurves(sc.renderSpec(), curves, o);
  for (size_t i = 0; i < a.pixels.size(); ++i) ASSERT_TRUE((a.pixels[i] == b.pixels[i]).all()) << "pixel " << i;
  o.spp = 64;
  const Film curves64 = renderCurves(sc.renderSpec(), curves, o);
  const Film voxels64 = renderScene(sc.renderSpec(), buildFiberVolume(sc), o);
  const double patchCurves = meanLuminance(curves64, 16, 16, 48, 48), patchVoxels = meanLuminance(voxels64, 16, 16, 48, 48);
  EXPECT_NEAR(patchCurves, patchVoxels, 0.1 * patchVoxels);
  EXPECT_GT(patchCurves, 1.5 * meanLuminance(curves64, 0, 60, 64, 64));
}

TEST(EndToEnd, StripesColourTheirRowsInBothRepresentations) {
  // The tiny patch's bottom two rows red, the top two blue: the medium's albedo grid and the
  // curves' per-fiber albedo both put red below and blue above (rows run up the image's -y).
  Scene sc = loadScene("data/tiny.json");
  sc.object.stripes = {{2, Rgb(0.9f, 0.15f, 0.1f)}, {2, Rgb(0.1f, 0.2f, 0.9f)}};
  RenderOptions o;
  o.threads = 2;
  FiberVolume v = buildFiberVolume(sc);
  ASSERT_TRUE(v.hasAlbedo());
  FiberCurves c = buildFiberCurves(sc);
  for (const Film& f : {renderScene(sc.renderSpec(), v, o), renderCurves(sc.renderSpec(), c, o)}) {
    auto redOverBlue = [&](int y0, int y1) {
      double r = 0, b = 0;
      for (int y = y0; y < y1; ++y)
        for (int x = 8; x < 56; ++x) {
          r += f.at(x, y).x();
          b += f.at(x, y).z();
        }
      return r / b;
    };
    EXPECT_GT(redOverBlue(38, 46), 2.0);  // the bottom rows
    EXPECT_LT(redOverBlue(18, 26), 0.5);  // the top rows
  }
}
