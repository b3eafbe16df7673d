// The phase functions (Jakob et al. 2010; Heitz et al. 2015) and their family: normalization,
// sampling, symmetry; scene parsing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "render/phase/fiber_microflake.h"
#include "render/phase/phase.h"
#include "render/phase/sggx.h"
#include "scene/scene.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"

using namespace knit;

namespace {
Eigen::Vector3f sphericalDir(double theta, double phi) {
  return Eigen::Vector3f(float(std::sin(theta) * std::cos(phi)), float(std::sin(theta) * std::sin(phi)), float(std::cos(theta)));
}

// The message of the InputError that parseScene(text, "s.json") throws ("no error" if none).
std::string sceneError(const std::string& text) {
  try {
    parseScene(text, "s.json");
  } catch (const InputError& e) {
    return std::string(e.what());
  }
  return std::string("no error");
}
}  // namespace

TEST(Microflake, DistributionIntegratesToOne) {
  for (double g : {0.05, 0.2, 0.5}) {
    FiberMicroflake mf(g);
    // D depends on u = m.f only: integral = 2 pi * integral of D(u) du over [-1, 1].
    const int n = 20000;
    double sum = 0;
    for (int i = 0; i < n; ++i) sum += mf.D(-1 + (i + 0.5) * 2.0 / n) * 2.0 / n;
    EXPECT_NEAR(2 * M_PI * sum, 1.0, 1e-4) << g;
  }
}

TEST(Microflake, ThinFiberLimitOfProjectedArea) {
  // For a lobe of vanishing width, sigma(w) -> sin(theta) / pi (a cylinder's projected area).
  FiberMicroflake mf(0.02);
  for (double c : {0.0, 0.3, 0.6, 0.9}) EXPECT_NEAR(mf.sigma(float(c)), std::sqrt(1 - c * c) / M_PI, 3e-3) << c;
}

TEST(Microflake, ReciprocityOfSigmaTimesPhase) {
  // sigma(wi) f(wi -> wo) = D(h) / 4 is symmetric in wi and wo.
  FiberMicroflake mf(0.25);
  const Eigen::Vector3f f = Eigen::Vector3f(0.1f, 0.9f, 0.2f).normalized();
  Rng rng(3);
  for (int k = 0; k < 100; ++k) {
    Eigen::Vector3f a = sphericalDir(std::acos(1 - 2 * rng.uniform()), 2 * M_PI * rng.uniform());
    Eigen::Vector3f b = sphericalDir(std::acos(1 - 2 * rng.uniform()), 2 * M_PI * rng.uniform());
    float ab = mf.sigma(std::abs(a.dot(f))) * mf.eval(a, b, f), ba = mf.sigma(std::abs(b.dot(f))) * mf.eval(b, a, f);
    EXPECT_NEAR(ab, ba, 1e-4f * std::max(1.f, ab));
  }
}

/// Pearson chi-square p-value of N sampled directions against a pdf over a (cos theta, phi)
/// grid (cells of expected count < 5 pooled; Wilson-Hilferty approximation), as pbrt and
/// Mitsuba test their BSDFs and phase functions.
template <class SampleFn, class PdfFn>
double chiSquarePValue(SampleFn&& sample, PdfFn&& pdf, int N) {
  const int nt = 20, np = 40, sub = 12;
  std::vector<double> obs(nt * np, 0), expct(nt * np, 0);
  for (int k = 0; k < N; ++k) {
    Eigen::Vector3f wo = sample();
    double ct = std::clamp(double(wo.z()), -1.0, 1.0), ph = std::atan2(wo.y(), wo.x());
    if (ph < 0) ph += 2 * M_PI;
    int i = std::min(nt - 1, int((ct + 1) / 2 * nt)), j = std::min(np - 1, int(ph / (2 * M_PI) * np));
    obs[i * np + j] += 1;
  }
  for (int i = 0; i < nt; ++i)
    for (int j = 0; j < np; ++j) {
      double s = 0;
      for (int a = 0; a < sub; ++a)
        for (int b = 0; b < sub; ++b) {
          double ct = -1 + (i + (a + 0.5) / sub) * 2.0 / nt, ph = (j + (b + 0.5) / sub) * 2 * M_PI / np;
          double st = std::sqrt(1 - ct * ct);
          s += pdf(Eigen::Vector3f(float(st * std::cos(ph)), float(st * std::sin(ph)), float(ct)));
        }
      expct[i * np + j] = s / (sub * sub) * (2.0 / nt) * (2 * M_PI / np) * N;
    }
  double chi2 = 0, pooledO = 0, pooledE = 0;
  int dof = -1;
  for (size_t c = 0; c < obs.size(); ++c) {
    if (expct[c] < 5) { pooledO += obs[c]; pooledE += expct[c]; continue; }
    chi2 += (obs[c] - expct[c]) * (obs[c] - expct[c]) / expct[c];
    ++dof;
  }
  if (pooledE > 5) { chi2 += (pooledO - pooledE) * (pooledO - pooledE) / pooledE; ++dof; }
  double z = (std::cbrt(chi2 / dof) - (1 - 2.0 / (9 * dof))) / std::sqrt(2.0 / (9 * dof));
  return 0.5 * std::erfc(z / std::sqrt(2.0));
}

/// Integral of f(wi -> wo) over all wo (midpoint rule in theta, phi).
template <class EvalFn>
double integrateSphere(EvalFn&& f) {
  const int nt = 800, np = 1600;
  double sum = 0;
  for (int i = 0; i < nt; ++i)
    for (int j = 0; j < np; ++j) {
      double th = (i + 0.5) * M_PI / nt, ph = (j + 0.5) * 2 * M_PI / np;
      sum += f(sphericalDir(th, ph)) * std::sin(th) * (M_PI / nt) * (2 * M_PI / np);
    }
  return sum;
}

TEST(Microflake, PhaseFunctionIntegratesToOne) {
  const Eigen::Vector3f f = Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized();
  for (double g : {0.1, 0.3}) {
    FiberMicroflake mf(g);
    for (auto wi : {Eigen::Vector3f(1, 0, 0), Eigen::Vector3f(0, 0.6f, 0.8f), f}) {
      wi.normalize();
      EXPECT_NEAR(integrateSphere([&](const Eigen::Vector3f& wo) { return mf.eval(wi, wo, f); }), 1.0, 0.01)
          << "g " << g << " wi " << wi.transpose();
    }
  }
}

// Sampling draws from an envelope of two parts whose shares depend on wi's angle to the fiber
// (FiberMicroflake::sample): wi across the fiber (the second part alone), along it (the first
// alone, and the basis across it taken from f), and oblique, at a smooth and a rough lobe. The
// sample's returned pdf must be eval()'s. Ten cases: each p-value above 0.001, a chance of
// about 1 % that a right sampler fails one. (At lobes of 0.1 and below the expected counts,
// from eval()'s tabulated projected area, are not accurate to the noise of 400000 samples;
// docs/PERFORMANCE.md has the sampler compared there with plain rejection from D by a
// two-sample test.)
TEST(Microflake, SamplingMatchesPdfChiSquare) {
  const Eigen::Vector3f f = Eigen::Vector3f(0.2f, 0.3f, 0.93f).normalized();
  const Eigen::Vector3f across = f.unitOrthogonal();
  int seed = 17;
  for (double g : {0.2, 0.3}) {
    FiberMicroflake mf(g);
    for (const Eigen::Vector3f& wi : {Eigen::Vector3f(Eigen::Vector3f(0.8f, 0.0f, 0.6f).normalized()), across, f,
                                      Eigen::Vector3f(-f), Eigen::Vector3f((0.3f * across + f).normalized())}) {
      Rng rng(seed++);
      double p = chiSquarePValue(
          [&] {
            Eigen::Vector3f wo;
            const float pdf = mf.sample(wi, f, rng, wo);
            EXPECT_EQ(pdf, mf.eval(wi, wo, f));
            return wo;
          },
          [&](const Eigen::Vector3f& wo) { return mf.eval(wi, wo, f); }, 400000);
      EXPECT_GT(p, 0.001) << "g " << g << " wi " << wi.transpose();
    }
  }
}

TEST(Sggx, ProjectedAreaIsTheIntegralOfTheVisibleFlakes) {
  // sigma(w) = integral of <w.m> D(m) dm = sqrt(w^T S w) (Heitz et al. 2015, Eq. 4 and 7).
  Eigen::Matrix3f S;
  S << 0.8f, 0.1f, 0.05f, 0.1f, 0.5f, -0.1f, 0.05f, -0.1f, 0.3f;
  Sggx sg(S);
  for (auto w : {Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0.6f, -0.8f, 0), Eigen::Vector3f(1, 1, 1).normalized()}) {
    double I = integrateSphere([&](const Eigen::Vector3f& m) { return std::max(0.f, w.dot(m)) * sg.D(m); });
    EXPECT_NEAR(I, sg.sigma(w), 0.01 * sg.sigma(w)) << w.transpose();
  }
}

TEST(Sggx, SpecularPhaseIntegratesToOneSamplesItsPdfAndIsReciprocal) {
  Sggx sg = Sggx::fiber(Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized(), 0.3f);
  const Eigen::Vector3f wi = Eigen::Vector3f(0.1f, 0.7f, 0.7f).normalized();
  EXPECT_NEAR(integrateSphere([&](const Eigen::Vector3f& wo) { return sg.eval(wi, wo); }), 1.0, 0.01);
  Rng rng(5);
  double p = chiSquarePValue([&] { Eigen::Vector3f wo; sg.sample(wi, rng, wo); return wo; },
                             [&](const Eigen::Vector3f& wo) { return sg.eval(wi, wo); }, 400000);
  EXPECT_GT(p, 0.01);
  for (int k = 0; k < 100; ++k) {
    Eigen::Vector3f a = sphericalDir(std::acos(1 - 2 * rng.uniform()), 2 * M_PI * rng.uniform());
    Eigen::Vector3f b = sphericalDir(std::acos(1 - 2 * rng.uniform()), 2 * M_PI * rng.uniform());
    float ab = sg.sigma(a) * sg.eval(a, b), ba = sg.sigma(b) * sg.eval(b, a);
    EXPECT_NEAR(ab, ba, 1e-4f * std::max(1.f, ab));
  }
}

TEST(Sggx, DiffusePhaseIntegratesToOneSamplesItsEvaluationAndIsReciprocal) {
  // Diffuse flakes (Heitz et al. 2015, Eq. 17): evaluated by the midpoint rule over the
  // visible-normal sampler's unit square; the sampler (visible normal, then its cosine lobe)
  // must follow that evaluation, and the jittered estimate must average to it.
  Sggx sg = Sggx::fiber(Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized(), 0.3f);
  const Eigen::Vector3f wi = Eigen::Vector3f(0.1f, 0.7f, 0.7f).normalized();
  double integral = 0;
  const int nt = 100, np = 200;
  for (int i = 0; i < nt; ++i)
    for (int j = 0; j < np; ++j) {
      const double th = (i + 0.5) * M_PI / nt, ph = (j + 0.5) * 2 * M_PI / np;
      integral += sg.evalDiffuse(wi, sphericalDir(th, ph), 24) * std::sin(th) * (M_PI / nt) * (2 * M_PI / np);
    }
  EXPECT_NEAR(integral, 1.0, 0.01);
  Rng rng(9);
  double p = chiSquarePValue([&] { Eigen::Vector3f wo; sg.sampleDiffuse(wi, rng, wo); return wo; },
                             [&](const Eigen::Vector3f& wo) { return sg.evalDiffuse(wi, wo, 16); }, 400000);
  EXPECT_GT(p, 0.01);
  for (int k = 0; k < 20; ++k) {
    Eigen::Vector3f a = sphericalDir(std::acos(1 - 2 * rng.uniform()), 2 * M_PI * rng.uniform());
    Eigen::Vector3f c = sphericalDir(std::acos(1 - 2 * rng.uniform()), 2 * M_PI * rng.uniform());
    const float ac = sg.sigma(a) * sg.evalDiffuse(a, c, 64), ca = sg.sigma(c) * sg.evalDiffuse(c, a, 64);
    EXPECT_NEAR(ac, ca, 0.01f * std::max(ac, ca) + 1e-4f);
    double sum = 0, sum2 = 0;
    const int draws = 4000;
    for (int m = 0; m < draws; ++m) {
      const double e = sg.estimateDiffuse(a, c, rng);
      sum += e;
      sum2 += e * e;
    }
    const double mean = sum / draws, se = std::sqrt(std::max(0.0, sum2 / draws - mean * mean) / draws);
    EXPECT_NEAR(mean, sg.evalDiffuse(a, c, 64), 4 * se + 1e-3 * sg.evalDiffuse(a, c, 64) + 1e-6);
  }
}

TEST(Sggx, MixedDirectionsAverageTheFibersMatrices) {
  // Where fibers along x and y meet, S = I - (1 - g^2) T with T = (x x^T + y y^T) / 2: rays
  // along z see both layers whole (sigma 1), rays along x see the y fibers and the x fibers
  // end-on; the phase function is still normalized and sampled exactly.
  const float g = 0.2f;
  Eigen::Matrix3f T = Eigen::Matrix3f::Zero();
  T(0, 0) = T(1, 1) = 0.5f;
  Sggx sg(Eigen::Matrix3f::Identity() - (1 - g * g) * T);
  EXPECT_NEAR(sg.sigma(Eigen::Vector3f(0, 0, 1)), 1.0f, 1e-6f);
  EXPECT_NEAR(sg.sigma(Eigen::Vector3f(1, 0, 0)), std::sqrt(1 - (1 - g * g) / 2), 1e-6f);
  const Eigen::Vector3f wi = Eigen::Vector3f(0.3f, 0.2f, 0.93f).normalized();
  EXPECT_NEAR(integrateSphere([&](const Eigen::Vector3f& wo) { return sg.eval(wi, wo); }), 1.0, 0.01);
  Rng rng(8);
  EXPECT_GT(chiSquarePValue([&] { Eigen::Vector3f wo; sg.sample(wi, rng, wo); return wo; },
                            [&](const Eigen::Vector3f& wo) { return sg.eval(wi, wo); }, 400000),
            0.01);
}

TEST(Sggx, ThinFiberMatchesTheFiberMicroflakesProjectedArea) {
  // Both distributions give a thin fiber the projected area of a cylinder, up to Jakob's
  // 1/pi normalization of D: sigma_sggx = pi sigma_jakob.
  FiberMicroflake mf(0.02);
  Sggx sg = Sggx::fiber(Eigen::Vector3f(0, 0, 1), 0.02f);
  for (double c : {0.0, 0.4, 0.8}) {
    Eigen::Vector3f w(float(std::sqrt(1 - c * c)), 0, float(c));
    EXPECT_NEAR(sg.sigma(w), M_PI * mf.sigma(float(c)), 0.01) << c;
  }
}

TEST(PhaseFamily, EveryKindIsNormalizedSamplesWhatItEvaluatesAndAgreesWithItsProjectedArea) {
  // Through the renderer's one interface (render/phase/phase.h): the phase function each kind
  // gives at a scattering point integrates to 1, its samples follow it (chi-square) with the
  // pdf it reports, only diffuse SGGX lacks a pdf, and the material's projected area, which
  // sets the extinction, is that of the point's own distribution.
  using transport::PhaseFunction;
  using Kind = PhaseFunction::Kind;
  const Eigen::Vector3f f = Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized();
  const Eigen::Vector3f wi = Eigen::Vector3f(0.1f, 0.7f, 0.7f).normalized();
  Eigen::Matrix3f T = Eigen::Matrix3f::Zero();
  T(0, 0) = 0.7f;
  T(1, 1) = 0.3f;
  for (Kind kind : {Kind::FiberMicroflake, Kind::Sggx, Kind::SggxDiffuse, Kind::Isotropic}) {
    SCOPED_TRACE(int(kind));
    const PhaseFunction pf(kind, 0.3);
    const transport::PointPhase p = pf.at(f, nullptr);
    EXPECT_EQ(transport::hasPdf(p), kind != Kind::SggxDiffuse);
    Rng rng(21);
    float pdf = 0;
    EXPECT_NEAR(integrateSphere([&](const Eigen::Vector3f& wo) { return transport::evalPhase(p, wi, wo, rng, pdf); }), 1.0,
                0.01);
    // The density the samples follow: the value itself, or for diffuse flakes its reference
    // evaluation (the point phase's own estimate is random).
    auto density = [&](const Eigen::Vector3f& wo) {
      if (kind == Kind::SggxDiffuse) return std::get<SggxDiffusePhase>(p).S.evalDiffuse(wi, wo, 16);
      return transport::evalPhase(p, wi, wo, rng, pdf);
    };
    EXPECT_GT(chiSquarePValue([&] { Eigen::Vector3f wo; transport::samplePhase(p, wi, rng, wo); return wo; }, density, 200000),
              0.01);
    for (int k = 0; k < 50; ++k) {
      Eigen::Vector3f wo;
      const float sampled = transport::samplePhase(p, wi, rng, wo);
      const float value = transport::evalPhase(p, wi, wo, rng, pdf);
      EXPECT_FLOAT_EQ(sampled, pdf);
      if (kind != Kind::SggxDiffuse) {
        EXPECT_FLOAT_EQ(value, pdf);
      }
    }
    // Projected area: the point distribution's, with SGGX divided by pi.
    const float c = std::abs(wi.dot(f));
    switch (kind) {
      case Kind::Isotropic:
        EXPECT_FLOAT_EQ(pf.sigma(c), 0.25f);
        break;
      case Kind::FiberMicroflake:
        EXPECT_FLOAT_EQ(pf.sigma(c), FiberMicroflake(0.3).sigma(c));
        break;
      default: {
        const Sggx& S = kind == Kind::Sggx ? std::get<SggxPhase>(p).S : std::get<SggxDiffusePhase>(p).S;
        EXPECT_NEAR(pf.sigma(c), S.sigma(wi) / M_PI, 1e-6);
        const transport::PointPhase q = pf.at(f, &T);
        const Sggx& Sq = kind == Kind::Sggx ? std::get<SggxPhase>(q).S : std::get<SggxDiffusePhase>(q).S;
        EXPECT_NEAR(pf.sigma(wi, T), Sq.sigma(wi) / M_PI, 1e-6);
      }
    }
    // The mean projected area is the average over the sphere.
    const double mean = integrateSphere([&](const Eigen::Vector3f& w) { return pf.sigma(std::abs(w.dot(f))); }) / (4 * M_PI);
    EXPECT_NEAR(pf.mean(), mean, 1e-4);
    EXPECT_GE(pf.sigmaMax() + 1e-6f, pf.sigma(0.f));
  }
}

TEST(Scene, ErrorsNameTheJsonPointer) {
  const auto err = sceneError;
  const std::string lights = R"("lights": [{"type": "environment"}])";
  EXPECT_EQ(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "yarn": {"ply_count": "three"}}]})"),
            "s.json: /objects/0/yarn/ply_count: expected an integer, got a string");
  EXPECT_EQ(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "stitches": [0, 4]}]})"),
            "s.json: /objects/0/stitches/0: expected columns in [1, 400], got 0");
  EXPECT_EQ(err(R"({)" + lights + R"(, "camera": {"fov_deg": 180}, "objects": [{"type": "knit_patch"}]})"),
            "s.json: /camera/fov_deg: expected a number in (0, 180), got 180");
  EXPECT_NE(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "colour": [1,0,0]}]})").find("/objects/0/colour: unknown key"),
            std::string::npos);
  EXPECT_EQ(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "pattern": ["KP", "KX"]}]})"),
            "s.json: /objects/0/pattern: bad chart: row 2, column 2: 'X', expected K or P");
  EXPECT_EQ(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch"}]})"), "no error");
  EXPECT_EQ(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "relax": true}]})"), "no error");
  EXPECT_NE(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "relax": 1}]})").find("/objects/0/relax"),
            std::string::npos);
  EXPECT_EQ(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "relax": {"contact_radius_mm": 0.4}}]})"), "no error");
  EXPECT_NE(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "relax": {"contact_radius_mm": 0}}]})")
                .find("/objects/0/relax/contact_radius_mm"),
            std::string::npos);
  EXPECT_NE(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "relax": {"radius": 0.4}}]})").find("/objects/0/relax/radius"),
            std::string::npos);
  {
    const Scene sc = parseScene(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "relax": {"contact_radius_mm": 0.4}}]})", "s.json");
    EXPECT_TRUE(sc.object.relax);
    EXPECT_DOUBLE_EQ(sc.object.relaxContactRadiusMm, 0.4);
  }
  EXPECT_EQ(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "stripes": [{"rows": 0, "albedo": [1, 0, 0]}]}]})"),
            "s.json: /objects/0/stripes/0/rows: expected an integer in [1, 400], got 0");
  EXPECT_NE(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "stripes": [{"rows": 2}]}]})").find("/objects/0/stripes/0/albedo"),
            std::string::npos);
  EXPECT_NE(err(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "stripes": []}]})").find("/objects/0/stripes"),
            std::string::npos);
  // Stripes repeat from the bottom row: 2 red, 1 blue.
  Scene sc = parseScene(R"({)" + lights + R"(, "objects": [{"type": "knit_patch", "stripes": [{"rows": 2, "albedo": [1, 0, 0]}, {"rows": 1, "albedo": [0, 0, 1]}]}]})", "s.json");
  for (int row : {0, 1, 3, 4}) EXPECT_EQ(sc.object.rowAlbedo(row).x(), 1.f) << row;
  for (int row : {2, 5}) EXPECT_EQ(sc.object.rowAlbedo(row).z(), 1.f) << row;
}

namespace {
template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST(Json, RepeatedKeysAreRefusedWithTheirPointer) {
  auto err = [](const std::string& text) { return errorOf([&] { parseJson(text, "f.json"); }); };
  EXPECT_EQ(err(R"({"a": 1, "a": 2})"), "f.json: /a: duplicate key, expected each key once per object");
  EXPECT_EQ(err(R"({"a": [1, {"b": 1, "c": {}, "b": 2}]})"), "f.json: /a/1/b: duplicate key, expected each key once per object");
  EXPECT_EQ(err(R"([[0], [1, {"k": 0, "k": 1}]])"), "f.json: /1/1/k: duplicate key, expected each key once per object");
  EXPECT_EQ(err(R"({"x/y": {"~": 1, "~": [2]}})"), "f.json: /x~1y/~0: duplicate key, expected each key once per object");
  // The same key in different objects is fine, and the document is the one nlohmann builds.
  const std::string text = R"({"a": {"k": 1}, "b": {"k": [1, 2.5, "s", null, true, {"k": {}}]}, "k": -3, "u": 18446744073709551615})";
  EXPECT_EQ(parseJson(text, "f.json"), nlohmann::json::parse(text));
  EXPECT_TRUE(parseJson(text, "f.json")["u"].is_number_unsigned());
}

TEST(Json, NestingIsBoundedBeforeParsing) {
  auto err = [](const std::string& text) { return errorOf([&] { parseJson(text, "f.json"); }); };
  EXPECT_EQ(err(std::string(100000, '[')),
            "f.json: line 1, column 257: nesting deeper than 256 (expected at most 256 arrays and objects inside each other)");
  EXPECT_EQ(err("{\"a\":\n" + std::string(300, '[')).rfind("f.json: line 2, column 256: nesting deeper than 256", 0), 0u);
  const std::string limit = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  EXPECT_EQ(parseJson(limit, "f.json").size(), 1u);
  // Brackets inside strings, escaped quotes included, do not count.
  const std::string strings = "[\"\\\"" + std::string(300, '[') + "\", " + std::string(255, '[') + std::string(255, ']') + "]";
  EXPECT_EQ(parseJson(strings, "f.json").size(), 2u);
}

TEST(Json, ParseErrorsNameLineAndColumn) {
  auto err = [](const std::string& text) { return errorOf([&] { parseJson(text, "f.json"); }); };
  EXPECT_EQ(err("[1,\n -1e400]"), "f.json: line 2, column 2: expected a number within the range of a double (about 1.8e308), got -1e400");
  EXPECT_EQ(err("{\"a\": 1e400}"), "f.json: line 1, column 7: expected a number within the range of a double (about 1.8e308), got 1e400");
  EXPECT_EQ(err("{\n  \"a\": tru }").rfind("f.json: line 2, column 11: not valid JSON: syntax error while parsing value - invalid literal", 0), 0u)
      << err("{\n  \"a\": tru }");
  EXPECT_EQ(err("{\"a\": 1,\n").rfind("f.json: line 2, column 1: not valid JSON: syntax error while parsing object key - unexpected end of input", 0), 0u)
      << err("{\"a\": 1,\n");
  EXPECT_EQ(err("").rfind("f.json: line 1, column 1: not valid JSON", 0), 0u) << err("");
  for (const std::string bad : {"{", "[1,]", "{\"a\" 1}", "\"\\x\"", "[1e400]", "\xff", "[1] [2]"}) {
    const std::string e = err(bad);
    EXPECT_EQ(e.rfind("f.json: line 1, column ", 0), 0u) << bad << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << bad << ": " << e;
    EXPECT_EQ(e.find("json.exception"), std::string::npos) << bad << ": " << e;
  }
}

TEST(Scene, AtMostOneGround) {
  const std::string lights = R"("lights": [{"type": "environment"}])";
  auto err = [&](const std::string& objects) { return errorOf([&] { parseScene("{" + lights + ", \"objects\": [" + objects + "]}", "s.json"); }); };
  EXPECT_EQ(err(R"({"type": "ground"}, {"type": "knit_patch"})"), "no error");
  EXPECT_EQ(err(R"({"type": "ground"}, {"type": "knit_patch"}, {"type": "ground", "height_mm": 1})"),
            "s.json: /objects/2: expected at most one ground per scene");
  EXPECT_EQ(err(R"({"type": "knit_patch", "voxel_size_mm": 0.2, "voxel_size_mm": 0.3})"),
            "s.json: /objects/0/voxel_size_mm: duplicate key, expected each key once per object");
}

TEST(TextFile, ReadsOnlyRegularFilesWithinTheLimit) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("knit_text_file_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string content("{\"a\": 1}\n\0tail", 13);
  std::ofstream(dir / "f.json", std::ios::binary) << content;
  EXPECT_EQ(readTextFile(dir / "f.json", "scene file"), content);
  EXPECT_EQ(readTextFile(dir / "f.json", "scene file", 13), content);
  EXPECT_EQ(errorOf([&] { readTextFile(dir / "f.json", "scene file", 12); }),
            (dir / "f.json").string() + ": expected a scene file of at most 12 bytes (the limit of text inputs, checked before reading), got 13 bytes");
  EXPECT_EQ(errorOf([&] { readTextFile(dir, "yarn file"); }), dir.string() + ": expected the yarn file to be a regular file, got a directory");
  EXPECT_EQ(errorOf([&] { readTextFile("/dev/zero", "pattern file"); }),
            "/dev/zero: expected the pattern file to be a regular file, got a character device");
  EXPECT_EQ(errorOf([&] { readTextFile(dir / "none.json", "scene file"); }),
            (dir / "none.json").string() + ": cannot open the scene file (No such file or directory)");
  fs::remove_all(dir);
  EXPECT_EQ(textPosition("ab\ncd", 0), "line 1, column 1");
  EXPECT_EQ(textPosition("ab\ncd", 2), "line 1, column 3");
  EXPECT_EQ(textPosition("ab\ncd", 3), "line 2, column 1");
  EXPECT_EQ(textPosition("ab\ncd", 99), "line 2, column 3");
}

TEST(Scene, IntegersAreReadExactlyNeverWrappedOrClamped) {
  const auto err = sceneError;
  const std::string head = R"({"lights": [{"type": "environment"}], )";
  const std::string patch = R"("objects": [{"type": "knit_patch"}]})";
  // 4294967360 = 2^32 + 64 rendered 64 pixels wide.
  EXPECT_EQ(err(head + R"("camera": {"resolution": [4294967360, 64]}, )" + patch),
            "s.json: /camera/resolution/0: expected a width in [1, 16384], got 4294967360");
  EXPECT_EQ(err(head + R"("camera": {"resolution": [64, 18446744073709551615]}, )" + patch),
            "s.json: /camera/resolution/1: expected a height in [1, 16384], got 18446744073709551615");
  EXPECT_EQ(err(head + R"("objects": [{"type": "knit_patch", "stitches": [4294967302, 4]}]})"),
            "s.json: /objects/0/stitches/0: expected columns in [1, 400], got 4294967302");
  EXPECT_EQ(err(head + R"("integrator": {"spp": 4294967297}, )" + patch),
            "s.json: /integrator/spp: expected an integer in [1, 1048576], got 4294967297");
  EXPECT_EQ(err(head + R"("integrator": {"seed": -1}, )" + patch),
            "s.json: /integrator/seed: expected an integer in [0, 18446744073709551615], got -1");
  EXPECT_EQ(err(head + R"("integrator": {"seed": 18446744073709551615}, )" + patch), "no error");
  // Floats: finite by JSON's grammar, and bounded so that the camera's arithmetic stays finite.
  EXPECT_EQ(err(head + R"("camera": {"position": [1e300, 0, 100]}, )" + patch),
            "s.json: /camera/position/0: expected a number in [-1e+06, 1e+06], got 1e+300");
  EXPECT_EQ(err(R"({"lights": [{"type": "environment", "radiance": [1e300, 1, 1]}], )" + patch),
            "s.json: /lights/0/radiance/0: expected a number in [0, 1e+06], got 1e+300");
  EXPECT_EQ(parseScene(head + R"("integrator": {"seed": 18446744073709551615}, )" + patch, "s.json").integrator.seed,
            18446744073709551615ull);
}
