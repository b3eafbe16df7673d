// The full yarn model (Ch. 5.4, Appendix 5.B): mapping, fourth level, migration, flyaways,
// the sampler, parameter files and fiber files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/json_object.h"
#include "yarn/flyaways.h"
#include "yarn/generator.h"
#include "yarn/sampler.h"
#include "yarn/yarn_io.h"
#include "yarn_fixtures.h"

using namespace knit;
namespace fs = std::filesystem;

namespace {
YarnParams quiet() { return regularYarn(30); }

Eigen::Vector3d centroid(const FiberSet& f, size_t first, size_t count, size_t i) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (size_t k = first; k < first + count; ++k) c += f[k].points[i].cast<double>();
  return c / double(count);
}

/// Mean of |d . T| / |d| over a ply's fibers, d the offset from the ply centre, T the ply
/// centre's tangent: zero when the cross-section is perpendicular to the ply's path.
double crossSectionTilt(const FiberSet& f, int perPly, size_t i) {
  Eigen::Vector3d c = centroid(f, 0, perPly, i);
  Eigen::Vector3d T = (centroid(f, 0, perPly, i + 1) - centroid(f, 0, perPly, i - 1)).normalized();
  double sum = 0;
  int n = 0;
  for (int k = 0; k < perPly; ++k) {
    Eigen::Vector3d d = f[k].points[i].cast<double>() - c;
    if (d.norm() < 1e-6) continue;
    sum += std::abs(d.dot(T)) / d.norm();
    ++n;
  }
  return sum / n;
}

double radialDistance(const Eigen::Vector3f& p) { return std::hypot(double(p.x()), double(p.y())); }
}  // namespace

TEST(YarnModel, LocalFrameKeepsThePlyCrossSectionPerpendicularToItsPath) {
  // Fig. 5.4: with the seed's local-frame mapping a ply's fibers lie in the plane across the
  // ply's own path; Zhao et al.'s global-axis shift keeps them in horizontal planes, tilted
  // against the ply by its helix angle (here atan(2 pi 0.38 / 4.8) = 26 degrees).
  YarnParams p = quiet();
  FiberSet local = generateRawYarn(p, 6.0, 3);
  p.mapping = HelixMapping::GlobalAxis;
  FiberSet global = generateRawYarn(p, 6.0, 3);
  for (size_t i : {10, 25, 40}) {
    EXPECT_LT(crossSectionTilt(local, p.fibersPerPly, i), 0.03) << i;
    EXPECT_GT(crossSectionTilt(global, p.fibersPerPly, i), 0.2) << i;
  }
}

TEST(YarnModel, PlyEllipseRatioIsRyOverRx) {
  // Same seed, same disc positions: squeezing the ply to r_y / r_x (Fig. 5.1c) scales the
  // fibers' spread along the radial direction, measured perpendicular to the ply's path,
  // by exactly that ratio relative to the round ply.
  auto spreadRatio = [](const YarnParams& p) {
    FiberSet f = generateRawYarn(p, 2.0, 8);
    const size_t i = 4;
    Eigen::Vector3d c = centroid(f, 0, p.fibersPerPly, i);
    Eigen::Vector3d T = (centroid(f, 0, p.fibersPerPly, i + 1) - centroid(f, 0, p.fibersPerPly, i - 1)).normalized();
    Eigen::Vector3d u = Eigen::Vector3d(c.x(), c.y(), 0).normalized(), v = u.cross(T);
    double su = 0, sv = 0;
    for (int k = 0; k < p.fibersPerPly; ++k) {
      Eigen::Vector3d d = f[k].points[i].cast<double>() - c;
      su += d.dot(u) * d.dot(u);
      sv += d.dot(v) * d.dot(v);
    }
    return std::sqrt(su / sv);
  };
  YarnParams round = quiet();
  round.fibersPerPly = 150;
  round.plyRadiusY = round.plyRadiusX;
  YarnParams squeezed = round;
  squeezed.plyRadiusY = 0.6 * squeezed.plyRadiusX;
  EXPECT_NEAR(spreadRatio(squeezed) / spreadRatio(round), 0.6, 0.02 * 0.6);
}

TEST(YarnModel, FourLevelsMakeACordOfYarns) {
  // Fig. 5.17 d-e: two yarns twisted into a cord; each yarn's centre winds around the cord
  // axis at the cord's twist radius with the cord's pitch.
  YarnParams p = quiet();
  p.fibersPerPly = 12;
  p.cord.count = 2;
  p.cord.pitch = 10.0;
  p.cord.twistRadius = 0.7;
  FiberSet f = generateRawYarn(p, 20.0, 4);
  const size_t perYarn = size_t(p.plyCount * p.fibersPerPly);
  ASSERT_EQ(f.size(), 2 * perYarn);
  const size_t n = f[0].points.size();
  double unwrapped = 0, prev = 0, radius = 0;
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3d c = centroid(f, 0, perYarn, i);
    radius += std::hypot(c.x(), c.y());
    double a = std::atan2(c.x(), c.y());
    if (i > 0) unwrapped += std::remainder(a - prev, 2 * M_PI);
    prev = a;
  }
  double dz = centroid(f, 0, perYarn, n - 1).z() - centroid(f, 0, perYarn, 0).z();
  EXPECT_NEAR(2 * M_PI * dz / unwrapped, p.cord.pitch, 0.01 * p.cord.pitch);
  EXPECT_NEAR(radius / n, p.cord.twistRadius, 0.02 * p.cord.twistRadius);
}

TEST(YarnModel, MigrationAmplitudeFollowsEq56) {
  // Eq. 5.6: s = 1 + j max(0, R_h) cos(...), R_h ~ N(0, 1) per helix. Half the fibers do not
  // migrate; over all fibers the relative amplitude (r_max - r_min) / (r_max + r_min) has mean
  // j E[max(0, R)] = j / sqrt(2 pi).
  YarnLevel lv;
  lv.count = 1000;
  lv.radius = 0.3;
  lv.disc = true;
  lv.pitch = 2.0;
  lv.migration = 0.2;
  FiberSet f = buildLevels({lv}, 60.0, 2.0 / 24, HelixMapping::LocalFrame, 0.01f, 0.01f, 12);
  int still = 0, counted = 0;
  double meanAmp = 0;
  for (const Fiber& fib : f) {
    double lo = 1e9, hi = 0;
    for (const auto& p : fib.points) {
      double r = radialDistance(p);
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
    if (hi < 1e-6) continue;  // the disc's centre fiber
    double amp = (hi - lo) / (hi + lo);
    if (amp < 1e-5) ++still;
    meanAmp += amp;
    ++counted;
  }
  meanAmp /= counted;
  const double half = 0.5, band = 2.576 * std::sqrt(0.25 / counted);
  EXPECT_NEAR(double(still) / counted, half, band);
  // Long-period helices (small R_h) show less than a full cosine over 60 mm; allow 12%.
  EXPECT_NEAR(meanAmp, lv.migration / std::sqrt(2 * M_PI), 0.12 * lv.migration / std::sqrt(2 * M_PI));
}

TEST(YarnModel, LoopShareMatchesLoopProbability) {
  // Over many flyaways the share of loops lies in the 99% binomial interval around p_l.
  YarnParams p = quiet();
  p.flyaways.loopProbability = 0.4;
  p.flyaways.count = 4000;
  p.flyaways.referenceLengthMm = 24;
  FlyawayStats st;
  generateYarn(p, 24.0, 5, &st);
  const int n = st.loops + st.hairs;
  EXPECT_EQ(st.rejected, 0);
  EXPECT_EQ(n, 4000);
  EXPECT_NEAR(double(st.loops) / n, 0.4, 2.576 * std::sqrt(0.4 * 0.6 / n));
}

TEST(YarnModel, HairsLeaveTheCoreAndLoopsKeepBothEndsInside) {
  YarnParams p = quiet();
  const double core = p.yarnRadius() * 1.02;
  const size_t raw = size_t(p.plyCount * p.fibersPerPly);
  // Hairs long enough that their tilt, l_hair s sin(beta) = 1.44 mm, exceeds the core's
  // diameter: whatever the twist did to the copied segment, the free end is outside.
  p.flyaways.count = 300;
  p.flyaways.hairLength = 4.0;
  p.flyaways.loopProbability = 0.0;
  FiberSet hairs = generateYarn(p, 24.0, 6);
  ASSERT_GT(hairs.size(), raw);
  for (size_t k = raw; k < hairs.size(); ++k) {
    const Fiber& h = hairs[k];
    double outer = std::max(radialDistance(h.points.front()), radialDistance(h.points.back()));
    double inner = std::min(radialDistance(h.points.front()), radialDistance(h.points.back()));
    EXPECT_GT(outer, core) << "hair " << k;
    EXPECT_LT(inner, core) << "hair " << k;  // rooted at its lowest point, inside the yarn
  }
  p.flyaways.loopProbability = 1.0;
  FiberSet loops = generateYarn(p, 24.0, 6);
  for (size_t k = raw; k < loops.size(); ++k) {
    const Fiber& l = loops[k];
    EXPECT_LT(radialDistance(l.points.front()), core) << "loop " << k;
    EXPECT_LT(radialDistance(l.points.back()), core) << "loop " << k;
    double peak = 0;
    for (const auto& q : l.points) peak = std::max(peak, radialDistance(q));
    EXPECT_GT(peak, radialDistance(l.points.front())) << "loop " << k;  // pulled out between its ends
  }
}

TEST(YarnModel, SameParametersSameFibersWithFlyaways) {
  YarnParams p;
  p.fibersPerPly = 20;
  FiberSet a = generateYarn(p, 10.0, 77), b = generateYarn(p, 10.0, 77);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i].points, b[i].points) << i;
}

TEST(YarnSampler, EverySetLiesInTable5B1AndFollowsTheHelixFormulas) {
  for (uint64_t s = 0; s < 400; ++s) {
    YarnParams p = sampleYarnParams(s);
    for (const ParamIssue& issue : checkYarnParams(p)) ADD_FAILURE() << "seed " << s << ": " << issue.key << " " << issue.message;
    EXPECT_GE(p.plyCount, 2);
    EXPECT_LE(p.plyCount, 6);
    EXPECT_GE(p.fibersPerPly, 40);
    EXPECT_LE(p.fibersPerPly, 200);
    EXPECT_GE(p.fiberRadiusX, p.fiberRadiusY);
    double rFrac = p.plyRadiusY / p.plyRadiusX;
    double lo = p.plyCount == 2 ? 0.67 : p.plyCount == 3 ? 0.72 : 0.85, hi = p.plyCount == 2 ? 0.9 : p.plyCount == 3 ? 0.91 : 0.95;
    EXPECT_GE(rFrac, lo - 1e-12);
    EXPECT_LE(rFrac, hi + 1e-12);
    double areaPly = p.fibersPerPly * p.fiberRadiusX * p.fiberRadiusY / (p.plyRadiusX * p.plyRadiusY);  // Eq. 5.18
    EXPECT_GE(areaPly, 0.035 - 1e-12);
    EXPECT_LE(areaPly, 0.215 + 1e-12);
    // Helix angles recovered from Eq. 5.27-5.28 lie in [50, 80] degrees; twists are opposite.
    double gammaPly = std::atan(p.plyPitch / (2 * M_PI * p.plyTwistRadius)) * 180 / M_PI;
    double gamma = std::atan(-p.fiberPitch / (2 * M_PI * p.plyRadiusX)) * 180 / M_PI;
    EXPECT_GE(gammaPly, 50 - 1e-9);
    EXPECT_LE(gammaPly, 80 + 1e-9);
    EXPECT_GE(gamma, 50 - 1e-9);
    EXPECT_LE(gamma, 80 + 1e-9);
    EXPECT_LT(p.fiberPitch, 0);
    EXPECT_GT(p.plyPitch, 0);
  }
  EXPECT_EQ(yarnParamsJson(sampleYarnParams(9)), yarnParamsJson(sampleYarnParams(9)));
}

TEST(YarnFiles, ParameterJsonRoundTrips) {
  YarnParams p = sampleYarnParams(3);
  p.cord.count = 2;
  p.mapping = HelixMapping::GlobalAxis;
  fs::path f = fs::temp_directory_path() / "knit_yarn_roundtrip.json";
  saveYarnFile(f, p);
  std::vector<std::string> warnings;
  YarnParams q = loadYarnFile(f, &warnings);
  EXPECT_EQ(yarnParamsJson(p), yarnParamsJson(q));
  EXPECT_TRUE(warnings.empty());
  fs::remove(f);
}

TEST(YarnFiles, RefusesRepeatedKeysDeepNestingAndFilesThatAreNotRegular) {
  const fs::path dir = fs::temp_directory_path() / "knit_yarn_hostile";
  fs::create_directories(dir);
  auto err = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    try {
      loadYarnFile(dir / name, nullptr);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(err("dup.json", "{\"ply_count\": \"two\", \"ply_count\": 2}"),
            (dir / "dup.json").string() + ": /ply_count: duplicate key, expected each key once per object");
  EXPECT_EQ(err("deep.json", "{\"seed\": " + std::string(100000, '[')).rfind((dir / "deep.json").string() + ": line 1, column 265: nesting deeper than 256", 0), 0u);
  EXPECT_EQ(err("big.json", "{\"seed\": 1e999}"), (dir / "big.json").string() + ": line 1, column 10: expected a number within the range of a double (about 1.8e308), got 1e999");
  EXPECT_EQ(err("ok.json", "{\"ply_count\": 2}"), "no error");
  try {
    loadYarnFile(dir, nullptr);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir.string() + ": expected the yarn file to be a regular file, got a directory");
  }
  fs::remove_all(dir);
}

TEST(YarnFiles, ImpossibleValuesAreErrorsAndOddOnesWarnings) {
  auto read = [](const std::string& text, std::vector<std::string>& warnings) {
    nlohmann::json j = nlohmann::json::parse(text);
    JsonObject o(j, "/yarn", "s.json");
    return readYarnParams(o, &warnings);
  };
  std::vector<std::string> w;
  try {
    read(R"({"ply_count": -2})", w);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "s.json: /yarn/ply_count: expected an integer in [1, 64], got -2");
  }
  try {
    read(R"({"ply_radius_x_mm": 0})", w);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "s.json: /yarn/ply_radius_x_mm: expected a number in (0, 50], got 0");
  }
  w.clear();
  YarnParams p = read(R"({"ply_count": 9, "fibers_per_ply": 64})", w);
  EXPECT_EQ(p.plyCount, 9);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], "s.json: /yarn/ply_count: 9 is outside the interval [2, 6] of Table 5.B.1");
}

TEST(YarnFiles, BccRoundTripAndHeader) {
  YarnParams p;
  p.fibersPerPly = 10;
  FiberSet f = generateYarn(p, 8.0, 2);
  fs::path file = fs::temp_directory_path() / "knit_fibers.bcc";
  writeFibersBcc(file, f);
  std::ifstream in(file, std::ios::binary);
  char h[8];
  in.read(h, 8);
  EXPECT_EQ(std::string(h, 3), "BCC");
  EXPECT_EQ((unsigned char)h[3], 0x44);
  EXPECT_EQ(std::string(h + 4, 2), "C0");
  EXPECT_EQ(h[6], 3);
  FiberSet g = readFibersBcc(file);
  ASSERT_EQ(g.size(), f.size());
  for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(g[i].points, f[i].points);
  fs::remove(file);
}

TEST(YarnFiles, ObjHasOnePolylinePerFiber) {
  YarnParams p;
  p.fibersPerPly = 6;
  FiberSet f = generateYarn(p, 4.0, 2);
  fs::path file = fs::temp_directory_path() / "knit_fibers.obj";
  writeFibersObj(file, f);
  std::ifstream in(file);
  std::string line;
  size_t v = 0, l = 0, total = 0;
  for (const auto& fib : f) total += fib.points.size();
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) ++v;
    if (line.rfind("l ", 0) == 0) ++l;
  }
  EXPECT_EQ(v, total);
  EXPECT_EQ(l, f.size());
  fs::remove(file);
}

TEST(YarnFiles, IntegersAreReadExactlyInTheirOwnTypeAndNamedWithTheirRange) {
  auto err = [](const std::string& text) {
    try {
      nlohmann::json j = nlohmann::json::parse(text);
      JsonObject o(j, "/yarn", "s.json");
      readYarnParams(o, nullptr);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // 2^64 - 1 was read through long long and reported as -1.
  EXPECT_EQ(err(R"({"ply_count": 18446744073709551615})"), "s.json: /yarn/ply_count: expected an integer in [1, 64], got 18446744073709551615");
  EXPECT_EQ(err(R"({"fibers_per_ply": 4294967297})"), "s.json: /yarn/fibers_per_ply: expected an integer in [1, 5000], got 4294967297");
  EXPECT_EQ(err(R"({"seed": -1})"), "s.json: /yarn/seed: expected an integer in [0, 18446744073709551615], got -1");
  EXPECT_EQ(err(R"({"seed": 1.5})"), "s.json: /yarn/seed: expected an integer, got a number");
  EXPECT_EQ(err(R"({"seed": 18446744073709551615})"), "no error");
}
