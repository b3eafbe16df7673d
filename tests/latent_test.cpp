// knitlatent's pieces: ONNX Runtime runs the exported decoders as numpy computes them;
// Theorem 1 of Trunz et al. 2022 (the Shapley order of a linear decoder's singular directions
// is the order of its singular values, also when they are close or repeated) and its corollary
// (the first k of the order give the best rank-k reconstruction, Eckart-Young-Mirsky); the
// sampling estimators agree with the exact values within their stated errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>

#include "core/error.h"
#include "neural/latents.h"
#include "neural/onnx_model.h"
#include "neural/shapley.h"
#include "render/image_io.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace knit;

namespace {
// Written by tests/latent/make_decoders.py (the CTest fixture latent_models).
const fs::path kModels = LATENT_MODELS_DIR;

json meta(const std::string& name) {
  std::ifstream in(kModels / (name + ".json"));
  return json::parse(in);
}

struct Case {
  OnnxModel model;
  LatentMatrix z;
  BatchDecoder dec;
  explicit Case(const std::string& name)
      : model(kModels / (name + ".onnx"), 1), z(readLatents(kModels / (name + ".npy"))) {
    dec = {z.cols, model.outputSize(), [this](const float* in, size_t count, float* out) { model.run(in, count, out); }};
  }
  ShapleyResult values(ShapleyMethod method, OutputNorm norm = OutputNorm::L2, double error = 0.01) {
    ShapleyOptions o;
    o.method = method;
    o.norm = norm;
    o.relativeError = error;
    o.seed = 7;
    return shapleyValues(dec, z.values, z.rows, o);
  }
};

}  // namespace

TEST(Onnx, DecodersRunAsNumpyComputesThem) {
  for (const char* name : {"linear_distinct", "linear_close", "linear_repeated", "mlp"}) {
    Case c(name);
    const json ref = meta(name)["reference"];
    std::vector<float> out(4 * c.model.outputSize());
    c.model.run(c.z.values.data(), 4, out.data());
    ASSERT_EQ(c.model.outputSize(), ref[0].size()) << name;
    for (size_t r = 0; r < 4; ++r)
      for (size_t o = 0; o < ref[r].size(); ++o) EXPECT_NEAR(out[r * ref[r].size() + o], ref[r][o].get<double>(), 1e-5) << name;
  }
}

TEST(Onnx, AFileThatIsNotAModelIsBadInput) {
  const fs::path f = fs::temp_directory_path() / "knit_not_a_model.onnx";
  std::ofstream(f) << "not a model";
  EXPECT_THROW(OnnxModel m(f), InputError);
  EXPECT_THROW(OnnxModel m(kModels / "missing.onnx"), InputError);
}

TEST(Theorem1, ShapleyOrderIsTheSingularValueOrder) {
  // Exact values under the Euclidean norm of the output's change: with |z_i| = 1 they are
  // sigma_i themselves, so the order is sigma's for distinct, close and repeated values.
  for (const char* name : {"linear_distinct", "linear_close", "linear_repeated"}) {
    Case c(name);
    const auto sigma = meta(name)["sigma"].get<std::vector<double>>();
    const ShapleyResult r = c.values(ShapleyMethod::Exact);
    for (size_t i = 0; i < sigma.size(); ++i) EXPECT_NEAR(r.values[i], sigma[i], 1e-5 * sigma[i]) << name << " dim " << i;
    // The order is sigma's; equal singular values (a tie) may come in either order.
    for (size_t a = 0; a + 1 < r.order.size(); ++a) EXPECT_GE(sigma[r.order[a]], sigma[r.order[a + 1]]) << name;
  }
}

TEST(Theorem1, TheFirstKOfTheOrderGiveTheBestRankKReconstruction) {
  // Eckart-Young-Mirsky: among all k-subsets of the dimensions, the first k of the Shapley
  // order reconstruct the decoded latents with the least squared error.
  Case c("linear_distinct");
  const size_t n = c.z.cols, m = c.z.rows, outs = c.model.outputSize();
  const ShapleyResult r = c.values(ShapleyMethod::Exact);
  std::vector<float> full(m * outs);
  c.model.run(c.z.values.data(), m, full.data());
  auto error = [&](unsigned mask) {
    std::vector<float> in(c.z.values), out(m * outs);
    for (size_t k = 0; k < m; ++k)
      for (size_t j = 0; j < n; ++j)
        if (!((mask >> j) & 1)) in[k * n + j] = 0;
    c.model.run(in.data(), m, out.data());
    double e = 0;
    for (size_t i = 0; i < out.size(); ++i) e += double(out[i] - full[i]) * double(out[i] - full[i]);
    return e;
  };
  for (size_t k = 1; k < n; ++k) {
    unsigned top = 0;
    for (size_t a = 0; a < k; ++a) top |= 1u << r.order[a];
    const double best = error(top);
    for (unsigned mask = 0; mask < (1u << n); ++mask)
      if (size_t(__builtin_popcount(mask)) == k) {
        EXPECT_GE(error(mask), best * (1 - 1e-5)) << "k = " << k << ", mask " << mask;
      }
  }
}

TEST(ShapleyEstimators, AgreeWithTheExactValuesWithinTheirErrors) {
  // A nonlinear decoder (two tanh layers), n = 10, m = 24, the seed's L1 change.
  Case c("mlp");
  const ShapleyResult exact = c.values(ShapleyMethod::Exact, OutputNorm::L1);
  EXPECT_EQ(exact.evaluations, uint64_t(c.z.rows) << c.z.cols);
  for (ShapleyMethod method : {ShapleyMethod::Permutation, ShapleyMethod::Stratified}) {
    const ShapleyResult est = c.values(method, OutputNorm::L1, 0.01);
    EXPECT_TRUE(est.converged) << methodName(method);
    const double top = *std::max_element(est.values.begin(), est.values.end());
    size_t within2 = 0;
    for (size_t i = 0; i < exact.values.size(); ++i) {
      // The stated error: at most 1 % of the largest value, and the truth within 4 of them.
      EXPECT_LE(est.standardErrors[i], 0.01 * top) << methodName(method);
      EXPECT_NEAR(est.values[i], exact.values[i], 4 * est.standardErrors[i]) << methodName(method) << " dim " << i;
      within2 += std::fabs(est.values[i] - exact.values[i]) <= 2 * est.standardErrors[i];
    }
    // About 95 % should lie within 2 standard errors; the errors are not understated.
    EXPECT_GE(within2, 7u) << methodName(method);
  }
}

TEST(ShapleyEstimators, OrderCloseSingularValuesWithinTheirErrors) {
  // Close singular values (1 % apart) with a sampling method: every adjacent pair the
  // estimate orders differently from sigma must be within its errors of a tie.
  Case c("linear_close");
  const auto sigma = meta("linear_close")["sigma"].get<std::vector<double>>();
  for (ShapleyMethod method : {ShapleyMethod::Permutation, ShapleyMethod::Stratified}) {
    const ShapleyResult r = c.values(method, OutputNorm::L2, 0.002);
    for (size_t a = 0; a + 1 < r.order.size(); ++a) {
      const int i = r.order[a], j = r.order[a + 1];
      if (sigma[i] < sigma[j]) {
        EXPECT_LE(r.values[i] - r.values[j], 2 * std::hypot(r.standardErrors[i], r.standardErrors[j])) << methodName(method);
      }
    }
  }
}

TEST(ShapleyEstimators, StopAtTheBudget) {
  Case c("mlp");
  ShapleyOptions o;
  o.method = ShapleyMethod::Permutation;
  o.relativeError = 1e-6;
  o.maxEvaluations = 5000;
  o.batch = 1000;
  const ShapleyResult r = shapleyValues(c.dec, c.z.values, c.z.rows, o);
  EXPECT_FALSE(r.converged);
  EXPECT_GE(r.evaluations, 5000u);
  EXPECT_LT(r.evaluations, 5000u + 1001u);  // at most one round past the budget
}

namespace {
ShapleyResult signedValues(Case& c, ShapleyMethod method, double error = 0.01) {
  ShapleyOptions o;
  o.method = method;
  o.contribution = Contribution::Signed;
  o.keepPerExample = true;
  o.relativeError = error;
  o.seed = 11;
  return shapleyValues(c.dec, c.z.values, c.z.rows, o);
}
std::vector<float> decode(Case& c, const std::vector<float>& z, size_t count) {
  std::vector<float> out(count * c.dec.outputs);
  c.dec.run(z.data(), count, out.data());
  return out;
}
}  // namespace

TEST(SignedShapley, ALinearDecodersValuesAreItsColumnsTimesTheLatent) {
  // d(z) = A z + b with the baseline 0: every marginal contribution of i is A_ci z_i, so the
  // game's Shapley value is exactly that, by the exact method and by permutation sampling.
  Case c("linear_distinct");
  const size_t n = c.z.cols, outs = c.dec.outputs;
  std::vector<float> basis((n + 1) * n, 0.0f);
  for (size_t i = 0; i < n; ++i) basis[(i + 1) * n + i] = 1.0f;
  const std::vector<float> d = decode(c, basis, n + 1);  // row 0: d(0); row i + 1: d(e_i)
  for (ShapleyMethod method : {ShapleyMethod::Exact, ShapleyMethod::Permutation}) {
    const ShapleyResult r = signedValues(c, method);
    ASSERT_EQ(r.perExample.size(), c.z.rows * n * outs);
    for (size_t k = 0; k < c.z.rows; k += 7)
      for (size_t i = 0; i < n; ++i)
        for (size_t o = 0; o < outs; ++o) {
          const double a = double(d[(i + 1) * outs + o]) - double(d[o]);
          EXPECT_NEAR(r.perExample[(k * n + i) * outs + o], a * c.z.row(k)[i], 1e-4) << methodName(method);
        }
  }
}

TEST(SignedShapley, ValuesAddUpToTheDecodersChangeAndStayBelowTheAbsoluteOnes) {
  // Efficiency: sum_i phi_ic(z) = d_c(z) - d_c(0), for the exact values and for every
  // permutation estimate (each chain telescopes). Triangle inequality: the signed value of a
  // dimension is at most its absolute one.
  Case c("mlp");
  const size_t n = c.z.cols, outs = c.dec.outputs, m = c.z.rows;
  std::vector<float> zero(n, 0.0f);
  const std::vector<float> d0 = decode(c, zero, 1), dz = decode(c, c.z.values, m);
  const ShapleyResult absolute = c.values(ShapleyMethod::Exact, OutputNorm::L1);
  for (ShapleyMethod method : {ShapleyMethod::Exact, ShapleyMethod::Permutation}) {
    const ShapleyResult r = signedValues(c, method);
    for (size_t k = 0; k < m; ++k)
      for (size_t o = 0; o < outs; ++o) {
        double sum = 0;
        for (size_t i = 0; i < n; ++i) sum += r.perExample[(k * n + i) * outs + o];
        EXPECT_NEAR(sum, double(dz[k * outs + o]) - double(d0[o]), 1e-4) << methodName(method);
      }
    for (size_t i = 0; i < n; ++i) EXPECT_LE(r.values[i], absolute.values[i] * (1 + 1e-6) + 1e-9) << methodName(method);
  }
}

TEST(SignedShapley, PermutationAgreesWithTheExactValuesWithinItsBound) {
  Case c("mlp");
  const ShapleyResult exact = signedValues(c, ShapleyMethod::Exact);
  const ShapleyResult est = signedValues(c, ShapleyMethod::Permutation, 0.02);
  EXPECT_TRUE(est.converged);
  for (size_t i = 0; i < exact.values.size(); ++i)
    EXPECT_NEAR(est.values[i], exact.values[i], est.standardErrors[i]) << "dim " << i;  // a bound, not a standard error
}

TEST(SignedShapley, LayeredIsExactWithEveryLayerAndWithinItsBoundOtherwise) {
  // Layered sampling with every coalition size enumerated is the exact method; with one layer
  // from each end and sampled sizes between, it keeps efficiency (the residual is spread over
  // the dimensions) and lies within its error bound of the exact values.
  Case c("mlp");
  const size_t n = c.z.cols, outs = c.dec.outputs, m = c.z.rows;
  const ShapleyResult exact = signedValues(c, ShapleyMethod::Exact);
  ShapleyOptions o;
  o.method = ShapleyMethod::Layered;
  o.contribution = Contribution::Signed;
  o.keepPerExample = true;
  o.layers = int(n / 2);
  const ShapleyResult all = shapleyValues(c.dec, c.z.values, m, o);
  EXPECT_EQ(all.layers, int(n / 2));
  for (size_t e = 0; e < exact.perExample.size(); ++e) ASSERT_NEAR(all.perExample[e], exact.perExample[e], 1e-5);
  o.layers = 1;
  o.relativeError = 0.02;
  o.seed = 5;
  const ShapleyResult est = shapleyValues(c.dec, c.z.values, m, o);
  EXPECT_TRUE(est.converged);
  std::vector<float> zero(n, 0.0f);
  const std::vector<float> d0 = decode(c, zero, 1), dz = decode(c, c.z.values, m);
  for (size_t k = 0; k < m; ++k)
    for (size_t q = 0; q < outs; ++q) {
      double sum = 0;
      for (size_t i = 0; i < n; ++i) sum += est.perExample[(k * n + i) * outs + q];
      EXPECT_NEAR(sum, double(dz[k * outs + q]) - double(d0[q]), 1e-4);
    }
  for (size_t i = 0; i < n; ++i) EXPECT_NEAR(est.values[i], exact.values[i], est.standardErrors[i]) << "dim " << i;
  o.contribution = Contribution::Absolute;
  EXPECT_THROW(shapleyValues(c.dec, c.z.values, m, o), std::invalid_argument);
}

TEST(SignedShapley, StratifiedIsRefused) {
  Case c("mlp");
  ShapleyOptions o;
  o.method = ShapleyMethod::Stratified;
  o.contribution = Contribution::Signed;
  EXPECT_THROW(shapleyValues(c.dec, c.z.values, c.z.rows, o), std::invalid_argument);
}

TEST(ShapleyEstimators, ExactRefusesBeyondTwentyDimensions) {
  BatchDecoder d{21, 1, [](const float*, size_t count, float* out) { std::fill(out, out + count, 0.0f); }};
  ShapleyOptions o;
  o.method = ShapleyMethod::Exact;
  EXPECT_THROW(shapleyValues(d, std::vector<float>(21, 1.0f), 1, o), std::invalid_argument);
}

TEST(Latents, NpyRoundTripAndBadFiles) {
  LatentMatrix m;
  m.rows = 3;
  m.cols = 2;
  m.values = {1, 2, 3, 4, 5, 6};
  const fs::path f = fs::temp_directory_path() / "knit_latents_test.npy";
  writeNpy(f, m);
  const LatentMatrix back = readLatents(f);
  EXPECT_EQ(back.rows, 3u);
  EXPECT_EQ(back.cols, 2u);
  EXPECT_EQ(back.values, m.values);
  m.values[4] = NAN;
  writeNpy(f, m);
  try {
    readLatents(f);
    FAIL() << "a NaN was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("row 2, column 0"), std::string::npos) << e.what();
  }
  std::ofstream(f) << "plain text";
  EXPECT_THROW(readLatents(f), InputError);
}

TEST(Latents, AnExrHoldsOneVectorPerRow) {
  // A float EXR written as knitrender writes its images: width n, height m, the first channel.
  Film film;
  film.width = 4;
  film.height = 3;
  film.pixels.resize(12);
  for (int i = 0; i < 12; ++i) film.pixels[size_t(i)] = {float(i) - 5.5f, 0.0f, 1.0f};
  const fs::path f = fs::temp_directory_path() / "knit_latents_test.exr";
  writeExr(f, film, {});
  const LatentMatrix m = readLatents(f);
  ASSERT_EQ(m.rows, 3u);
  ASSERT_EQ(m.cols, 4u);
  for (size_t i = 0; i < 12; ++i) EXPECT_EQ(m.values[i], float(i) - 5.5f);
}
