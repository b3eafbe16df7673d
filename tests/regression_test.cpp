// Regression image tests (as Mitsuba 3 tests its renders): small scenes rendered at 1024 spp
// (the curves at 4096) with another seed are compared per pixel with committed high-sample references
// (tests/data/regression/NAME.ref.exr, their per-pixel variance NAME.var.exr, both made by
// scripts/make-references.sh) by a z-test. A changed image fails and says where. The scenes
// cover the fiber microflake (stockinette), SGGX with colour (a relaxed garter patch),
// sggx_diffuse with colour stripes under a sphere light (a rib), a straight yarn's flyaways,
// and the explicit-curve reference (NAME_curves: rendered with renderCurves).
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "scene/fiber_object.h"
#include "render/image_io.h"
#include "render/integrator.h"

using namespace knit;

namespace {

struct Verdict {
  bool pass;
  std::string report;
};

/// Per pixel and channel, z = (test - ref) / sqrt(var_ref (1 + n_ref / n_test)): the
/// per-sample variance comes from the reference's n_ref samples, a far better estimate than
/// the test's own few (which misses the rare bright paths of a pixel). Pixels with a
/// two-sided p-value below 0.01 are counted per channel. Under the null hypothesis each count
/// is Binomial(N, 0.01); the image fails when a count exceeds that distribution's 99.9%
/// quantile (normal approximation), and the report names the failing region.
Verdict zTest(const Film& test, double nTest, const Film& ref, const Film& refVar, double nRef) {
  const int N = test.width * test.height;
  const double alpha = 0.01, limit = N * alpha + 3.09 * std::sqrt(N * alpha * (1 - alpha)) + 1;
  std::ostringstream os;
  bool pass = true;
  for (int c = 0; c < 3; ++c) {
    int failing = 0, x0 = test.width, y0 = test.height, x1 = -1, y1 = -1, wx = 0, wy = 0;
    double worst = 0;
    for (int y = 0; y < test.height; ++y)
      for (int x = 0; x < test.width; ++x) {
        double d = double(test.at(x, y)[c]) - ref.at(x, y)[c];
        double v = double(refVar.at(x, y)[c]) * (1 + nRef / nTest);
        double z = v > 0 ? std::abs(d) / std::sqrt(v) : (std::abs(d) > 1e-6 ? 1e9 : 0.0);
        if (std::erfc(z / std::sqrt(2.0)) < alpha) {
          ++failing;
          x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
        }
        if (z > worst) worst = z, wx = x, wy = y;
      }
    os << "channel " << "RGB"[c] << ": " << failing << " of " << N << " pixels fail (limit " << int(limit) << ")";
    if (failing > 0) os << " within x " << x0 << ".." << x1 << ", y " << y0 << ".." << y1;
    os << ", worst |z| " << worst << " at (" << wx << ", " << wy << ")\n";
    if (failing > limit) pass = false;
  }
  return {pass, os.str()};
}

constexpr int kTestSpp = 1024;

bool isCurves(const std::string& name) { return name.size() > 7 && name.compare(name.size() - 7, 7, "_curves") == 0; }

// The curves are tested at 4x the samples: their sub-pixel fibers are aliased, so a pixel's
// noise is about twice the medium's at the same spp (docs/PERFORMANCE.md, voxels against the
// curve reference), and a sample costs a quarter as much; at 1024 spp a 5% darker thin yarn
// was detected by 17 failing pixels against a limit of 17.
int testSpp(bool curves) { return curves ? 4 * kTestSpp : kTestSpp; }

Film renderTest(const Scene& sc, bool curves) {
  RenderOptions o;
  o.threads = 2;
  o.spp = testSpp(curves);
  if (curves) return renderCurves(sc.renderSpec(), buildFiberCurves(sc), o);
  FiberVolume v = buildFiberVolume(sc);
  return renderScene(sc.renderSpec(), v, o);
}

Verdict compare(const Film& test, const std::string& base, bool curves) {
  Film ref = readImage(base + ".ref.exr"), refVar = readImage(base + ".var.exr");
  const double nRef = std::stod(readImageAttribute(base + ".ref.exr", "knit:spp"));
  if (ref.width != test.width || ref.height != test.height) return {false, "reference size differs"};
  return zTest(test, testSpp(curves), ref, refVar, nRef);
}

class Regression : public ::testing::TestWithParam<std::string> {};

}  // namespace

TEST_P(Regression, MatchesTheReferenceImage) {
  const std::string base = "data/regression/" + GetParam();
  Scene sc = loadScene(base + ".json");
  sc.integrator.seed = 2;  // independent of the reference's samples
  Verdict v = compare(renderTest(sc, isCurves(GetParam())), base, isCurves(GetParam()));
  EXPECT_TRUE(v.pass) << v.report;
  RecordProperty("report", v.report);
}

TEST_P(Regression, DetectsAFivePercentChangeOfAlbedo) {
  // The test's power: the same scene with 5% darker fibers must fail it.
  const std::string base = "data/regression/" + GetParam();
  Scene sc = loadScene(base + ".json");
  sc.integrator.seed = 2;
  sc.object.albedo *= 0.95f;
  for (auto& stripe : sc.object.stripes) stripe.albedo *= 0.95f;
  Verdict v = compare(renderTest(sc, isCurves(GetParam())), base, isCurves(GetParam()));
  EXPECT_FALSE(v.pass) << v.report;
  RecordProperty("report", v.report);
}

INSTANTIATE_TEST_SUITE_P(Scenes, Regression, ::testing::Values("stockinette", "straight_yarn", "relaxed_sggx", "stripes_sphere",
                                                                "straight_yarn_curves"));
