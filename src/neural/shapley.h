// Shapley values of the latent dimensions of an encoder-decoder, with the decoder as the
// coalition function (Trunz et al. 2022, Sec. 3.3, Eq. 2): a dimension outside the coalition
// is set to the baseline 0, a dimension's contribution to a coalition S is the absolute
// change of the decoder's output when it joins, |d(z_{S+i}) - d(z_S)| summed over the output
// components (or its Euclidean norm), and the value averages it over m example latents z:
//   phi_i = 1/m sum_z sum_{S subset of N\{i}} |S|!(n-|S|-1)!/n! * |d(z_{S+i}) - d(z_S)|.
// The ordering by phi, its cumulative share and the k that covers a share choose how many
// dimensions to keep (Algorithm 1).
// The signed contribution is the textbook Shapley value of the game v(S) = d_c(z_S) for each
// latent vector z and output component c (what SHAP explainers estimate, Lundberg and Lee 2017):
//   phi_ic(z) = sum_{S subset of N\{i}} |S|!(n-|S|-1)!/n! * (d_c(z_{S+i}) - d_c(z_S)),
// and a dimension's value is its global importance 1/m sum_z sum_c |phi_ic(z)| (or the norm
// of phi_i(z) over c). By the triangle inequality it is at most the absolute contribution.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/progress.h"

namespace knit {

/// A decoder run on a batch: `z` holds count x n latent values, `out` receives count x outputs.
struct BatchDecoder {
  size_t n = 0, outputs = 0;
  std::function<void(const float* z, size_t count, float* out)> run;
};

enum class ShapleyMethod {
  Exact,        ///< every coalition: 2^n decoder evaluations per latent (n <= 20)
  Permutation,  ///< random orders in antithetic pairs (an order and its reverse): n evaluations an order
  Stratified,   ///< by coalition size (Eq. 3; Maleki et al. 2013), Neyman allocation: 2 evaluations a sample
  /// Signed only: Eq. 3 with the outer coalition sizes enumerated (every coalition of at most L
  /// and at least n - L dimensions: those strata are exact) and the sizes between by stratified
  /// SVARM (Kolpaczki et al. 2024): each decoded coalition updates a mean of every dimension.
  Layered,
};

/// How the change of the output is measured: the seed's componentwise absolute values summed
/// (L1), or the Euclidean norm (L2, the norm under which Theorem 1 orders by singular values).
enum class OutputNorm { L1, L2 };

/// The change a dimension makes: |d(z_{S+i}) - d(z_S)| inside the sum over coalitions (the
/// seed's), or the signed change, whose sum is taken before the norm (per latent vector).
enum class Contribution { Absolute, Signed };

struct ShapleyOptions {
  ShapleyMethod method = ShapleyMethod::Permutation;
  OutputNorm norm = OutputNorm::L1;
  Contribution contribution = Contribution::Absolute;
  /// Signed: keep every phi_ic(z) in ShapleyResult::perExample (m x n x outputs).
  bool keepPerExample = false;
  uint64_t seed = 1;
  /// Sampling stops when every value's standard error is at most this share of the largest
  /// value (after a first pass over every latent vector)...
  double relativeError = 0.01;
  /// ...or after this many decoder evaluations (0: no limit).
  uint64_t maxEvaluations = 0;
  size_t batch = 4096;  ///< latents per decoder call
  /// Layered: the exact layers L from each end (-1: the largest whose coalitions cost at most
  /// half the budget per latent vector, or without a budget at most n^2 coalitions).
  int layers = -1;
  ProgressFn progress;  ///< stage "shapley", fraction of the budget or of the error target
};

struct ShapleyResult {
  std::vector<double> values, standardErrors;  ///< per latent dimension (errors 0 for exact)
  /// Signed, with keepPerExample: phi_ic(z) at [(z * n + i) * outputs + c]. The standard errors
  /// of signed sampling bound the value's error: 1/m sum_z sum_c se(phi_ic(z)) (L1).
  std::vector<float> perExample;
  std::vector<int> order;                      ///< dimensions by decreasing value
  std::vector<double> cumulative;              ///< share of the total covered by the first k + 1 of the order
  uint64_t evaluations = 0;                    ///< decoder evaluations (latent vectors decoded)
  double seconds = 0;
  bool converged = true;  ///< the error target was met (false: stopped by the budget)
  int layers = 0;         ///< layered: the exact layers from each end
};

/// Throws std::invalid_argument for an exact computation beyond n = 20 or more than 1 GiB of
/// outputs per latent vector (2^n x outputs floats), a signed sampling whose per-example
/// accumulators (m x n x outputs) pass 1 GiB, signed stratified sampling (not provided),
/// knit::Cancelled when progress asks.
/// ShapleyResult::layers reports the exact layers the layered method used.
ShapleyResult shapleyValues(const BatchDecoder& decoder, const std::vector<float>& latents, size_t m,
                            const ShapleyOptions& options);

/// The smallest k whose first k dimensions of the order cover `share` of the total.
size_t dimensionsCovering(const ShapleyResult& r, double share);

const char* methodName(ShapleyMethod m);

}  // namespace knit
