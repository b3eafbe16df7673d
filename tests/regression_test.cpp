// Regression image tests (as Mitsuba 3 tests its renders): small scenes rendered at 1024 spp
// with another seed are compared per pixel with committed high-sample references
// (tests/data/regression/NAME.ref.exr, their per-pixel variance NAME.var.exr, both made by
// scripts/make-references.sh) by a z-test. A changed image fails and says where.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "render/fiber_object.h"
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

Film renderTest(const Scene& sc) {
  FiberVolume v = buildFiberVolume(sc);
  RenderOptions o;
  o.threads = 2;
  o.spp = kTestSpp;
  return renderScene(sc, v, o);
}

Verdict compare(const Film& test, const std::string& base) {
  Film ref = readImage(base + ".ref.exr"), refVar = readImage(base + ".var.exr");
  const double nRef = std::stod(readImageAttribute(base + ".ref.exr", "knit:spp"));
  if (ref.width != test.width || ref.height != test.height) return {false, "reference size differs"};
  return zTest(test, kTestSpp, ref, refVar, nRef);
}

class Regression : public ::testing::TestWithParam<std::string> {};

}  // namespace

TEST_P(Regression, MatchesTheReferenceImage) {
  const std::string base = "data/regression/" + GetParam();
  Scene sc = loadScene(base + ".json");
  sc.integrator.seed = 2;  // independent of the reference's samples
  Verdict v = compare(renderTest(sc), base);
  EXPECT_TRUE(v.pass) << v.report;
  RecordProperty("report", v.report);
}

TEST_P(Regression, DetectsAFivePercentChangeOfAlbedo) {
  // The test's power: the same scene with 5% darker fibers must fail it.
  const std::string base = "data/regression/" + GetParam();
  Scene sc = loadScene(base + ".json");
  sc.integrator.seed = 2;
  sc.object.albedo *= 0.95f;
  Verdict v = compare(renderTest(sc), base);
  EXPECT_FALSE(v.pass) << v.report;
  RecordProperty("report", v.report);
}

INSTANTIATE_TEST_SUITE_P(Scenes, Regression, ::testing::Values("stockinette", "straight_yarn"));
