#include "neural/shapley.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "core/random.h"

#include <tbb/parallel_for.h>

namespace knit {
namespace {

double change(const float* a, const float* b, size_t k, OutputNorm norm) {
  double s = 0;
  if (norm == OutputNorm::L1) {
    for (size_t o = 0; o < k; ++o) s += std::fabs(double(a[o]) - double(b[o]));
    return s;
  }
  for (size_t o = 0; o < k; ++o) {
    const double d = double(a[o]) - double(b[o]);
    s += d * d;
  }
  return std::sqrt(s);
}

// The same in float arithmetic, which the compiler vectorizes: the exact method's inner loop
// (n 2^n pairs per latent vector). A float sum of one output vector's terms is exact to about
// 1e-7 of it, far below any estimator's error.
double changeF(const float* a, const float* b, size_t k, OutputNorm norm) {
  float s = 0;
  if (norm == OutputNorm::L1) {
    for (size_t o = 0; o < k; ++o) s += std::fabs(a[o] - b[o]);
    return s;
  }
  for (size_t o = 0; o < k; ++o) s += (a[o] - b[o]) * (a[o] - b[o]);
  return std::sqrt(double(s));
}

// The norm of a signed change over the output components.
double norm(const double* v, size_t k, OutputNorm norm) {
  double s = 0;
  if (norm == OutputNorm::L1) {
    for (size_t o = 0; o < k; ++o) s += std::fabs(v[o]);
    return s;
  }
  for (size_t o = 0; o < k; ++o) s += v[o] * v[o];
  return std::sqrt(s);
}

// Running mean and sum of squared deviations (Welford).
struct Running {
  uint64_t count = 0;
  double mean = 0, m2 = 0;
  void add(double x) {
    ++count;
    const double d = x - mean;
    mean += d / double(count);
    m2 += d * (x - mean);
  }
  double variance() const { return count > 1 ? m2 / double(count - 1) : 0; }
};

// The decoder's calls, counted and batched.
struct Evaluator {
  const BatchDecoder& d;
  uint64_t evaluations = 0;
  void run(const std::vector<float>& in, size_t count, std::vector<float>& out) {
    out.resize(count * d.outputs);
    if (count) d.run(in.data(), count, out.data());
    evaluations += count;
  }
};

void finish(ShapleyResult& r, std::chrono::steady_clock::time_point t0) {
  const size_t n = r.values.size();
  r.order.resize(n);
  std::iota(r.order.begin(), r.order.end(), 0);
  std::stable_sort(r.order.begin(), r.order.end(), [&](int a, int b) { return r.values[a] > r.values[b]; });
  const double total = std::accumulate(r.values.begin(), r.values.end(), 0.0);
  r.cumulative.resize(n);
  double run = 0;
  for (size_t k = 0; k < n; ++k) {
    run += r.values[r.order[k]];
    r.cumulative[k] = total > 0 ? run / total : double(k + 1) / double(n);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void report(const ShapleyOptions& o, double fraction) {
  if (o.progress && !o.progress("shapley", std::clamp(fraction, 0.0, 1.0))) throw Cancelled{};
}

// ---------------------------------------------------------------------------------------
// Eq. 2 summed over every coalition: the decoder at all 2^n masks of each latent vector, then
// every pair (M, M + i) weighted by |M|!(n-|M|-1)!/n!.
ShapleyResult exact(const BatchDecoder& dec, const std::vector<float>& z, size_t m, const ShapleyOptions& opt) {
  const size_t n = dec.n;
  if (n > 20) throw std::invalid_argument("exact Shapley values enumerate 2^n coalitions: n = " + std::to_string(n) +
                                          " is beyond 20; use --method permutation or stratified");
  const size_t masks = size_t(1) << n;
  if (double(masks) * double(dec.outputs) * 4 > double(1u << 30))
    throw std::invalid_argument("exact Shapley values keep 2^n x outputs = " + std::to_string(masks * dec.outputs) +
                                " floats per latent vector, beyond 1 GiB; use a sampling method");
  // w(s) = s!(n-s-1)!/n! = 1 / (n C(n-1, s)).
  std::vector<double> w(n);
  for (size_t s = 0; s < n; ++s) {
    double c = 1;
    for (size_t k = 1; k <= s; ++k) c = c * double(n - 1 - s + k) / double(k);
    w[s] = 1.0 / (double(n) * c);
  }
  Evaluator ev{dec};
  ShapleyResult r;
  r.values.assign(n, 0.0);
  r.standardErrors.assign(n, 0.0);
  std::vector<float> all(masks * dec.outputs), in, out;
  std::vector<double> signedPhi(n);
  if (opt.contribution == Contribution::Signed && opt.keepPerExample) r.perExample.assign(m * n * dec.outputs, 0.0f);
  const size_t chunk = std::max<size_t>(1, opt.batch);
  for (size_t k = 0; k < m; ++k) {
    const float* zk = z.data() + k * n;
    for (size_t start = 0; start < masks; start += chunk) {
      const size_t count = std::min(chunk, masks - start);
      in.assign(count * n, 0.0f);
      for (size_t c = 0; c < count; ++c)
        for (size_t j = 0; j < n; ++j)
          if (((start + c) >> j) & 1) in[c * n + j] = zk[j];
      ev.run(in, count, out);
      std::copy(out.begin(), out.end(), all.begin() + std::ptrdiff_t(start * dec.outputs));
    }
    if (opt.contribution == Contribution::Signed) {
      // phi_ic = sum over M without i of w(|M|) (d_c(M + i) - d_c(M)), one dimension a task.
      tbb::parallel_for(size_t(0), n, [&](size_t i) {
        std::vector<double> phi(dec.outputs, 0.0);
        const size_t bit = size_t(1) << i;
        for (size_t mask = 0; mask < masks; ++mask) {
          if (mask & bit) continue;
          const double ws = w[size_t(__builtin_popcountll(mask))];
          const float* with = &all[(mask | bit) * dec.outputs];
          const float* base = &all[mask * dec.outputs];
          for (size_t c = 0; c < dec.outputs; ++c) phi[c] += ws * (double(with[c]) - double(base[c]));
        }
        signedPhi[i] = norm(phi.data(), dec.outputs, opt.norm);
        if (opt.keepPerExample)
          std::copy(phi.begin(), phi.end(), r.perExample.begin() + std::ptrdiff_t((k * n + i) * dec.outputs));
      });
      for (size_t i = 0; i < n; ++i) r.values[i] += signedPhi[i];
      report(opt, double(k + 1) / double(m));
      continue;
    }
    // Every pair (M, M + i), in fixed blocks of masks summed in block order, so that the
    // result does not depend on the thread count.
    const size_t blocks = std::min<size_t>(masks, 256), perBlock = (masks + blocks - 1) / blocks;
    std::vector<double> partial(blocks * n, 0.0);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
      double* phi = partial.data() + b * n;
      for (size_t mask = b * perBlock; mask < std::min(masks, (b + 1) * perBlock); ++mask) {
        if (mask == masks - 1) continue;  // the full coalition has no dimension to add (and no weight w[n])
        const double ws = w[size_t(__builtin_popcountll(mask))];
        const float* base = &all[mask * dec.outputs];
        for (size_t i = 0; i < n; ++i)
          if (!((mask >> i) & 1)) phi[i] += ws * changeF(&all[(mask | (size_t(1) << i)) * dec.outputs], base, dec.outputs, opt.norm);
      }
    });
    for (size_t b = 0; b < blocks; ++b)
      for (size_t i = 0; i < n; ++i) r.values[i] += partial[b * n + i];
    report(opt, double(k + 1) / double(m));
  }
  for (auto& v : r.values) v /= double(m);
  r.evaluations = ev.evaluations;
  return r;
}

// ---------------------------------------------------------------------------------------
// The stopping rule shared by the sampling methods: every standard error at most the share
// of the largest value, once every latent vector was used; or the budget is spent.
struct Stop {
  const ShapleyOptions& o;
  size_t m;
  bool done(const std::vector<double>& values, const std::vector<double>& errors, uint64_t samples, uint64_t evaluations,
            bool& converged) const {
    const double top = *std::max_element(values.begin(), values.end());
    const double worst = *std::max_element(errors.begin(), errors.end());
    const double target = o.relativeError * top;
    const bool covered = samples >= m;
    // Fraction done: the error falls as 1/sqrt(samples), so (target / error)^2 of the work is done.
    double f = worst > 0 ? (target / worst) * (target / worst) : 1.0;
    if (!covered) f = std::min(f, double(samples) / double(m));
    if (o.maxEvaluations) f = std::max(f, double(evaluations) / double(o.maxEvaluations));
    report(o, f);
    converged = covered && worst <= target;
    return converged || (o.maxEvaluations && evaluations >= o.maxEvaluations);
  }
};

ShapleyResult sampled(const std::vector<double>& values, const std::vector<double>& errors, uint64_t evaluations, bool converged) {
  ShapleyResult r;
  r.values = values;
  r.standardErrors = errors;
  r.evaluations = evaluations;
  r.converged = converged;
  return r;
}

// A round of permutation sampling: pairsPerRound random orders, each with its reverse (pair p
// uses latent vector (first + p) mod m), and their chains of n coalitions as decoder inputs:
// chain c's row t holds the first t + 1 dimensions of its order.
void antitheticChains(Rng& rng, const std::vector<float>& z, size_t n, size_t m, size_t pairsPerRound, uint64_t first,
                      std::vector<std::vector<int>>& orders, std::vector<size_t>& latentOf, std::vector<float>& in) {
  std::vector<int> perm(n);
  orders.clear();
  latentOf.clear();
  for (size_t p = 0; p < pairsPerRound; ++p) {
    std::iota(perm.begin(), perm.end(), 0);
    for (size_t a = n; a-- > 1;) std::swap(perm[a], perm[size_t(rng.uniformInt(0, int(a)))]);
    orders.push_back(perm);
    orders.emplace_back(perm.rbegin(), perm.rend());
    latentOf.push_back(size_t((first + p) % m));
  }
  in.assign(orders.size() * n * n, 0.0f);
  for (size_t c = 0; c < orders.size(); ++c) {
    const float* zk = z.data() + latentOf[c / 2] * n;
    float* chain = in.data() + c * n * n;
    for (size_t t = 0; t < n; ++t) {
      if (t) std::copy(chain + (t - 1) * n, chain + t * n, chain + t * n);
      chain[t * n + size_t(orders[c][t])] = zk[orders[c][t]];
    }
  }
}

// Permutation sampling (Castro et al. 2009) in antithetic pairs: an order and its reverse give
// every dimension two marginal contributions whose errors are negatively correlated. A chain of
// n decoder calls (the empty coalition is decoded once) gives all n contributions of an order.
ShapleyResult permutation(const BatchDecoder& dec, const std::vector<float>& z, size_t m, const ShapleyOptions& opt) {
  const size_t n = dec.n;
  Evaluator ev{dec};
  std::vector<float> in(n, 0.0f), out, d0;
  ev.run(in, 1, d0);  // d(0): the baseline
  std::vector<Running> acc(n);
  Rng rng(opt.seed, 0x5348);
  const size_t pairsPerRound = std::max<size_t>(1, opt.batch / (2 * n));
  std::vector<double> values(n), errors(n);
  std::vector<std::vector<int>> orders;
  std::vector<size_t> latentOf;
  uint64_t pairs = 0;
  const Stop stop{opt, m};
  for (bool converged = false;;) {
    antitheticChains(rng, z, n, m, pairsPerRound, pairs, orders, latentOf, in);
    ev.run(in, orders.size() * n, out);
    std::vector<double> delta(2 * n);
    for (size_t p = 0; p < pairsPerRound; ++p) {
      for (size_t h = 0; h < 2; ++h) {
        const size_t c = 2 * p + h;
        const float* chain = out.data() + c * n * dec.outputs;
        for (size_t t = 0; t < n; ++t) {
          const float* before = t ? chain + (t - 1) * dec.outputs : d0.data();
          delta[h * n + size_t(orders[c][t])] = change(chain + t * dec.outputs, before, dec.outputs, opt.norm);
        }
      }
      for (size_t i = 0; i < n; ++i) acc[i].add(0.5 * (delta[i] + delta[n + i]));
    }
    pairs += pairsPerRound;
    for (size_t i = 0; i < n; ++i) {
      values[i] = acc[i].mean;
      errors[i] = std::sqrt(acc[i].variance() / double(acc[i].count));
    }
    if (stop.done(values, errors, pairs, ev.evaluations, converged)) return sampled(values, errors, ev.evaluations, converged);
  }
}

// The signed contribution by permutation sampling in antithetic pairs: the pairs cycle through
// the latent vectors, and each (z, i, c) keeps the running sum and sum of squares of its
// pair means; phi_ic(z) is their mean. A value's error bound is the mean over z of the sum (L1)
// or the root of the sum of squares (L2) of the standard errors of phi_ic(z) over c.
ShapleyResult permutationSigned(const BatchDecoder& dec, const std::vector<float>& z, size_t m, const ShapleyOptions& opt) {
  const size_t n = dec.n, outs = dec.outputs;
  if (double(m) * double(n) * double(outs) * 16 > double(1u << 30))
    throw std::invalid_argument("signed Shapley values keep m x n x outputs = " + std::to_string(m * n * outs) +
                                " running sums, beyond 1 GiB; use fewer latent vectors (--samples)");
  Evaluator ev{dec};
  std::vector<float> in(n, 0.0f), out, d0;
  ev.run(in, 1, d0);
  std::vector<double> sum(m * n * outs, 0.0), sq(m * n * outs, 0.0);
  std::vector<uint64_t> count(m, 0);
  Rng rng(opt.seed, 0x5347);
  const size_t pairsPerRound = std::max<size_t>(1, opt.batch / (2 * n));
  std::vector<double> values(n), errors(n), delta(2 * n * outs);
  std::vector<std::vector<int>> orders;
  std::vector<size_t> latentOf;
  uint64_t pairs = 0;
  const Stop stop{opt, m};
  ShapleyResult r;
  for (bool converged = false;;) {
    antitheticChains(rng, z, n, m, pairsPerRound, pairs, orders, latentOf, in);
    ev.run(in, orders.size() * n, out);
    for (size_t p = 0; p < pairsPerRound; ++p) {
      for (size_t h = 0; h < 2; ++h) {
        const size_t c = 2 * p + h;
        const float* chain = out.data() + c * n * outs;
        for (size_t t = 0; t < n; ++t) {
          const float* before = t ? chain + (t - 1) * outs : d0.data();
          const float* after = chain + t * outs;
          double* d = &delta[(h * n + size_t(orders[c][t])) * outs];
          for (size_t o = 0; o < outs; ++o) d[o] = double(after[o]) - double(before[o]);
        }
      }
      const size_t k = latentOf[p];
      ++count[k];
      for (size_t i = 0; i < n; ++i)
        for (size_t o = 0; o < outs; ++o) {
          const double a = 0.5 * (delta[i * outs + o] + delta[(n + i) * outs + o]);
          sum[(k * n + i) * outs + o] += a;
          sq[(k * n + i) * outs + o] += a * a;
        }
    }
    pairs += pairsPerRound;
    std::fill(values.begin(), values.end(), 0.0);
    std::fill(errors.begin(), errors.end(), 0.0);
    std::vector<double> phi(outs), se(outs);
    for (size_t k = 0; k < m; ++k) {
      const double c = double(count[k]);
      for (size_t i = 0; i < n; ++i) {
        const double* s1 = &sum[(k * n + i) * outs];
        const double* s2 = &sq[(k * n + i) * outs];
        for (size_t o = 0; o < outs; ++o) {
          phi[o] = c > 0 ? s1[o] / c : 0.0;
          // One pair gives no spread: the whole estimate counts as uncertain.
          se[o] = c > 1 ? std::sqrt(std::max(0.0, (s2[o] - s1[o] * s1[o] / c) / (c - 1)) / c) : std::fabs(phi[o]);
        }
        values[i] += norm(phi.data(), outs, opt.norm) / double(m);
        errors[i] += norm(se.data(), outs, opt.norm) / double(m);
      }
    }
    if (stop.done(values, errors, pairs, ev.evaluations, converged)) {
      r = sampled(values, errors, ev.evaluations, converged);
      break;
    }
  }
  if (opt.keepPerExample) {
    r.perExample.resize(m * n * outs);
    for (size_t k = 0; k < m; ++k)
      for (size_t e = 0; e < n * outs; ++e)
        r.perExample[k * n * outs + e] = count[k] ? float(sum[k * n * outs + e] / double(count[k])) : 0.0f;
  }
  return r;
}

// Stratified by coalition size (Eq. 3: phi_i = 1/n sum_j E_j[...], Maleki et al. 2013): the
// stratum (i, j) samples a random coalition of j other dimensions and a latent vector; after a
// first round of a few samples each, every round gives the strata samples in proportion to
// their standard deviation (Neyman allocation), which minimizes the variance of the sum.
ShapleyResult stratified(const BatchDecoder& dec, const std::vector<float>& z, size_t m, const ShapleyOptions& opt) {
  const size_t n = dec.n, strata = n * n;
  Evaluator ev{dec};
  std::vector<float> in(n, 0.0f), out, d0;
  ev.run(in, 1, d0);
  std::vector<Running> acc(strata);  // index i * n + j
  Rng rng(opt.seed, 0x5354);
  std::vector<double> values(n), errors(n);
  std::vector<int> others(n);
  uint64_t samples = 0, nextLatent = 0;
  const Stop stop{opt, m};
  const size_t perRound = std::max<size_t>(strata, opt.batch / 2);
  std::vector<size_t> alloc(strata, 4);  // first round: 4 samples a stratum
  for (bool converged = false;;) {
    // Inputs: for each sample, z_S and z_{S+i} (j = 0 uses the decoded baseline for z_S).
    std::vector<std::pair<size_t, size_t>> job;  // (stratum, row of z_{S+i}); z_S is the row before
    in.clear();
    for (size_t s = 0; s < strata; ++s) {
      const size_t i = s / n, j = s % n;
      for (size_t k = 0; k < alloc[s]; ++k) {
        const float* zk = z.data() + size_t(nextLatent++ % m) * n;
        // A random j-subset of the other dimensions: a partial Fisher-Yates shuffle.
        size_t c = 0;
        for (size_t d = 0; d < n; ++d)
          if (d != i) others[c++] = int(d);
        for (size_t a = 0; a < j; ++a) std::swap(others[a], others[a + size_t(rng.uniformInt(0, int(n - 2 - a)))]);
        const size_t row = in.size() / n;
        in.resize(in.size() + 2 * n, 0.0f);
        float* without = in.data() + row * n;
        for (size_t a = 0; a < j; ++a) without[others[a]] = zk[others[a]];
        float* with = without + n;
        std::copy(without, without + n, with);
        with[i] = zk[i];
        job.emplace_back(s, row + 1);
      }
    }
    ev.run(in, in.size() / n, out);
    for (const auto& [s, row] : job) {
      const size_t j = s % n;
      const float* before = j == 0 ? d0.data() : out.data() + (row - 1) * dec.outputs;
      acc[s].add(change(out.data() + row * dec.outputs, before, dec.outputs, opt.norm));
    }
    samples += job.size();
    // phi_i = 1/n sum_j mean_ij, Var = 1/n^2 sum_j s_ij^2 / c_ij.
    for (size_t i = 0; i < n; ++i) {
      double v = 0, var = 0;
      for (size_t j = 0; j < n; ++j) {
        const Running& a = acc[i * n + j];
        v += a.mean;
        var += a.variance() / double(std::max<uint64_t>(a.count, 1));
      }
      values[i] = v / double(n);
      errors[i] = std::sqrt(var) / double(n);
    }
    if (stop.done(values, errors, samples, ev.evaluations, converged)) return sampled(values, errors, ev.evaluations, converged);
    // Neyman allocation of the next round: in proportion to each stratum's standard deviation.
    std::vector<double> sd(strata);
    double total = 0;
    for (size_t s = 0; s < strata; ++s) total += sd[s] = std::sqrt(acc[s].variance());
    std::fill(alloc.begin(), alloc.end(), 0);
    if (total <= 0) {
      std::fill(alloc.begin(), alloc.end(), 1);
      continue;
    }
    size_t given = 0;
    std::vector<std::pair<double, size_t>> rest;
    for (size_t s = 0; s < strata; ++s) {
      const double share = double(perRound) * sd[s] / total;
      alloc[s] = size_t(share);
      given += alloc[s];
      rest.emplace_back(share - double(alloc[s]), s);
    }
    std::sort(rest.rbegin(), rest.rend());
    for (size_t k = 0; given < perRound && k < rest.size(); ++k, ++given) ++alloc[rest[k].second];
  }
}

// ---------------------------------------------------------------------------------------
// Layered sampling: stratified SVARM (Kolpaczki et al. 2024, "Approximating the Shapley value
// without marginal contributions") with exact outer layers. Eq. 3 splits phi_i into strata by
// coalition size j, and each stratum's expected marginal contribution into two means of the
// decoder's output: E_j[d(z_{S+i})] over coalitions of size j + 1 that hold i (plus) and
// E_j[d(z_S)] over coalitions of size j that do not (minus). So one decoded coalition S of size
// s updates the plus mean of stratum s - 1 of every i in S and the minus mean of stratum s of
// every i outside it: n estimates from one evaluation, where a marginal contribution serves one.
// The outer sizes hold few coalitions and the largest differences (a dimension joining the empty
// or the almost full set): every coalition of size <= L and >= n - L is decoded (as KernelSHAP's
// implementation enumerates whole subset sizes from both ends while its budget allows), which
// makes the strata j < L and j >= n - L exact, and the minus mean of stratum L and the plus mean
// of stratum n - L - 1. The sizes between are sampled uniformly, then a coalition of that size
// uniformly; samples go round robin over the latent vectors. The sampled means are of the
// residual of an additive control variate (Goldwasser and Hooker 2023 use control variates for
// Shapley estimates): lin(S) = d(0) + sum_{l in S} a_l with a_l the mean of d({l}) - d(0) and
// d(N) - d(N - l), both in the layers (L >= 1), whose stratum means are known in closed form,
// so only what the additive part does not explain is sampled.
// Absolute: |d(z_{S+i}) - d(z_S)| is not a difference of two means, so the absolute contribution
// is only computed exactly here (all sizes in layers) and otherwise refused.
// Signed: each latent vector keeps its own strata; a value's error bound is as in
// permutationSigned, with a stratum's variance the sum of its plus and minus mean variances.
ShapleyResult layered(const BatchDecoder& dec, const std::vector<float>& z, size_t m, const ShapleyOptions& opt) {
  const size_t n = dec.n, outs = dec.outputs;
  if (n > 62) throw std::invalid_argument("layered sampling keeps coalitions as 64-bit masks: n = " + std::to_string(n) + " is beyond 62");
  if (opt.contribution != Contribution::Signed)
    throw std::invalid_argument("layered sampling estimates signed contributions (means of the decoder's output); "
                                "use permutation or stratified for the absolute one");
  if (n < 2) throw std::invalid_argument("layered sampling needs at least 2 latent dimensions");
  std::vector<std::vector<double>> binom(n + 1, std::vector<double>(n + 1, 0.0));
  for (size_t a = 0; a <= n; ++a) {
    binom[a][0] = 1;
    for (size_t b = 1; b <= a; ++b) binom[a][b] = binom[a - 1][b - 1] + (b < a ? binom[a - 1][b] : 0.0);
  }
  auto layerCost = [&](size_t L) {
    double c = 0;
    for (size_t s = 0; s <= n; ++s)
      if (s <= L || s + L >= n) c += binom[n][s];
    return c;
  };
  // At L = n / 2 every size is a layer and the result is exact.
  const size_t maxL = n / 2;
  size_t L = 0;
  if (opt.layers >= 0) {
    L = std::min<size_t>(size_t(opt.layers), maxL);
  } else {
    const double perVector = opt.maxEvaluations ? double(opt.maxEvaluations) / double(m) : 0;
    // Without a budget: layers that cost at most n^2 coalitions, what one sample per
    // (dimension, size) stratum costs with marginal contributions.
    const double cap = perVector > 0 ? 0.5 * perVector : double(n) * double(n);
    while (L + 1 <= maxL && layerCost(L + 1) <= cap) ++L;
  }
  const bool allExact = n <= 2 * L + 1;
  const size_t lo = L + 1, hi = n - L - 1;  // sampled sizes (when not allExact)
  const double bytes = double(m) * double(n) * double(n) * double(outs) * 8 * 4 + layerCost(L) * double(outs + n) * 4;
  if (bytes > double(1u << 30))
    throw std::invalid_argument("layered sampling keeps " + std::to_string(size_t(bytes / double(1 << 20))) +
                                " MiB of strata for m = " + std::to_string(m) + ", beyond 1 GiB; use fewer latent vectors (--samples)");
  Evaluator ev{dec};
  std::vector<size_t> sizes;
  for (size_t s = 0; s <= n; ++s)
    if (s <= L || s + L >= n) sizes.push_back(s);
  std::vector<std::vector<uint64_t>> layerMasks(n + 1);
  for (size_t s : sizes) {
    uint64_t v = s ? (uint64_t(1) << s) - 1 : 0;
    if (!s) {
      layerMasks[0] = {0};
      continue;
    }
    const uint64_t end = uint64_t(1) << n;
    while (v < end) {
      layerMasks[s].push_back(v);
      const uint64_t t = v | (v - 1);  // Gosper's hack: the next larger mask of the same popcount
      v = (t + 1) | (((~t & -~t) - 1) >> (__builtin_ctzll(v) + 1));
    }
  }
  auto rank = [&](uint64_t mask) {  // colex rank among the masks of its popcount
    double r = 0;
    size_t k = 0;
    for (size_t b = 0; b < n; ++b)
      if ((mask >> b) & 1) r += binom[b][++k];
    return size_t(r);
  };
  std::vector<size_t> layerOffset(n + 1, 0);
  size_t layerRows = 0;
  for (size_t s : sizes) {
    layerOffset[s] = layerRows;
    layerRows += layerMasks[s].size();
  }
  // Per (z, i, j): exact[] holds an exact stratum's E_j (or the exact minus mean at j = L and
  // the exact plus mean at j = n - L - 1); plus/minus sums and sums of squares and counts for the
  // sampled means.
  const size_t cells = m * n * n;
  std::vector<double> exactPart(cells * outs, 0.0), pSum(cells * outs, 0.0), pSq(cells * outs, 0.0), mSum(cells * outs, 0.0),
      mSq(cells * outs, 0.0);
  std::vector<uint32_t> pCount(cells, 0), mCount(cells, 0);
  auto cell = [&](size_t k, size_t i, size_t j) { return (k * n + i) * n + j; };
  std::vector<float> in, out, layerOut;
  std::vector<double> dFull(m * outs), dEmpty(m * outs), additive(m * n * outs, 0.0), additiveSum(m * outs, 0.0);
  for (size_t k = 0; k < m; ++k) {
    const float* zk = z.data() + k * n;
    in.assign(layerRows * n, 0.0f);
    for (size_t s : sizes)
      for (size_t r = 0; r < layerMasks[s].size(); ++r)
        for (size_t b = 0; b < n; ++b)
          if ((layerMasks[s][r] >> b) & 1) in[(layerOffset[s] + r) * n + b] = zk[b];
    ev.run(in, layerRows, layerOut);
    auto row = [&](size_t s, uint64_t mask) { return &layerOut[(layerOffset[s] + rank(mask)) * outs]; };
    std::copy_n(row(n, (uint64_t(1) << n) - 1), outs, &dFull[k * outs]);
    std::copy_n(row(0, 0), outs, &dEmpty[k * outs]);
    if (L >= 1)  // the additive control variate: a_j = (d({j}) - d(0) + d(N) - d(N - j)) / 2
      for (size_t j = 0; j < n; ++j) {
        const uint64_t bit = uint64_t(1) << j;
        const float* one = row(1, bit);
        const float* allBut = row(n - 1, ((uint64_t(1) << n) - 1) & ~bit);
        for (size_t o = 0; o < outs; ++o)
          additive[(k * n + j) * outs + o] =
              0.5 * (double(one[o]) - dEmpty[k * outs + o] + dFull[k * outs + o] - double(allBut[o]));
      }
    for (size_t j = 0; j < n; ++j) {
      const bool exactStratum = allExact || j < L || j >= n - L;
      if (exactStratum) {  // E_j[d(S + i) - d(S)] over every S of size j without i
        const double w = 1.0 / binom[n - 1][j];
        for (uint64_t S : layerMasks[j]) {
          const float* without = row(j, S);
          for (size_t i = 0; i < n; ++i) {
            if ((S >> i) & 1) continue;
            const float* with = row(j + 1, S | (uint64_t(1) << i));
            double* dst = &exactPart[cell(k, i, j) * outs];
            for (size_t o = 0; o < outs; ++o) dst[o] += w * (double(with[o]) - double(without[o]));
          }
        }
        continue;
      }
      if (j == L) {  // the minus mean of stratum L: every coalition of size L without i
        const double w = 1.0 / binom[n - 1][L];
        for (uint64_t S : layerMasks[L]) {
          const float* v = row(L, S);
          for (size_t i = 0; i < n; ++i) {
            if ((S >> i) & 1) continue;
            double* dst = &exactPart[cell(k, i, j) * outs];
            for (size_t o = 0; o < outs; ++o) dst[o] -= w * double(v[o]);
          }
        }
      }
      if (j == n - L - 1) {  // the plus mean of stratum n - L - 1: every coalition of size n - L with i
        const double w = 1.0 / binom[n - 1][n - L - 1];
        for (uint64_t S : layerMasks[n - L]) {
          const float* v = row(n - L, S);
          for (size_t i = 0; i < n; ++i) {
            if (!((S >> i) & 1)) continue;
            double* dst = &exactPart[cell(k, i, j) * outs];
            for (size_t o = 0; o < outs; ++o) dst[o] += w * double(v[o]);
          }
        }
      }
    }
    report(opt, 0.0);
  }
  for (size_t k = 0; k < m; ++k)
    for (size_t j = 0; j < n; ++j)
      for (size_t o = 0; o < outs; ++o) additiveSum[k * outs + o] += additive[(k * n + j) * outs + o];
  // The control variate's means over a stratum, in closed form: lin(S) = d(0) + sum_{l in S} a_l
  // averages d(0) + a_i + j/(n-1) (A - a_i) over the coalitions of size j + 1 with i (plus) and
  // d(0) + j/(n-1) (A - a_i) over those of size j without i (minus), A = sum_l a_l.
  auto linMean = [&](size_t k, size_t i, size_t j, size_t o, bool plus) {
    const double ai = additive[(k * n + i) * outs + o];
    return dEmpty[k * outs + o] + (plus ? ai : 0.0) + double(j) / double(n - 1) * (additiveSum[k * outs + o] - ai);
  };
  std::vector<double> values(n), errors(n);
  // phi_ic(z): exact parts plus sampled means; a mean without samples yet is the mean over the
  // stratum's other dimensions (the same size), with its spread as the error.
  auto phiOf = [&](size_t k, size_t i, std::vector<double>& phi, std::vector<double>& var) {
    std::fill(phi.begin(), phi.end(), 0.0);
    std::fill(var.begin(), var.end(), 0.0);
    for (size_t j = 0; j < n; ++j) {
      const double* e = &exactPart[cell(k, i, j) * outs];
      for (size_t o = 0; o < outs; ++o) phi[o] += e[o];
      if (allExact || j < L || j >= n - L) continue;
      auto addMean = [&](const std::vector<double>& s1v, const std::vector<double>& s2v, const std::vector<uint32_t>& cnt,
                         double sign) {
        const size_t c0 = cell(k, i, j);
        double c = cnt[c0];
        const double* s1 = &s1v[c0 * outs];
        const double* s2 = &s2v[c0 * outs];
        for (size_t o = 0; o < outs; ++o) {
          const double lin = linMean(k, i, j, o, sign > 0);
          if (c > 0) {
            const double mean = s1[o] / c;  // of the residual v - lin
            phi[o] += sign * (mean + lin);
            var[o] += c > 1 ? std::max(0.0, (s2[o] - s1[o] * mean) / (c - 1)) / c : mean * mean;
          } else {
            double t1 = 0, t2 = 0, tc = 0;  // the same size, pooled over the other dimensions
            for (size_t i2 = 0; i2 < n; ++i2) {
              const size_t c2 = cell(k, i2, j);
              t1 += s1v[c2 * outs + o];
              t2 += s2v[c2 * outs + o];
              tc += cnt[c2];
            }
            const double mean = tc > 0 ? t1 / tc : 0.0;
            phi[o] += sign * (mean + lin);
            var[o] += tc > 1 ? std::max(0.0, (t2 - t1 * mean) / (tc - 1)) : mean * mean;
          }
        }
      };
      if (j + 1 != n - L) addMean(pSum, pSq, pCount, +1.0);
      if (j != L) addMean(mSum, mSq, mCount, -1.0);
    }
    for (size_t o = 0; o < outs; ++o) {
      phi[o] /= double(n);
      var[o] = std::sqrt(var[o]) / double(n);  // now the standard error
    }
  };
  // Efficiency: sum_i phi_ic(z) = d_c(z) - d_c(0), both decoded in the layers. The residual of
  // the independent stratum estimates is spread in proportion to their variances, the
  // least-variance correction under that constraint (a constrained least-squares combination);
  // each variance shrinks by the factor 1 - var_i / sum var.
  auto vectorPhi = [&](size_t k, std::vector<double>& phi, std::vector<double>& se) {  // n x outs each
    std::vector<double> p(outs), s(outs);
    for (size_t i = 0; i < n; ++i) {
      phiOf(k, i, p, s);
      std::copy(p.begin(), p.end(), phi.begin() + std::ptrdiff_t(i * outs));
      std::copy(s.begin(), s.end(), se.begin() + std::ptrdiff_t(i * outs));
    }
    if (allExact) return;
    for (size_t o = 0; o < outs; ++o) {
      double resid = dFull[k * outs + o] - dEmpty[k * outs + o], total = 0;
      for (size_t i = 0; i < n; ++i) {
        resid -= phi[i * outs + o];
        total += se[i * outs + o] * se[i * outs + o];
      }
      if (total <= 0) continue;
      for (size_t i = 0; i < n; ++i) {
        const double v = se[i * outs + o] * se[i * outs + o];
        phi[i * outs + o] += resid * v / total;
        se[i * outs + o] = std::sqrt(v * (1 - v / total));
      }
    }
  };
  auto estimate = [&]() {
    std::fill(values.begin(), values.end(), 0.0);
    std::fill(errors.begin(), errors.end(), 0.0);
    std::vector<double> phi(n * outs), se(n * outs);
    for (size_t k = 0; k < m; ++k) {
      vectorPhi(k, phi, se);
      for (size_t i = 0; i < n; ++i) {
        values[i] += norm(&phi[i * outs], outs, opt.norm) / double(m);
        errors[i] += norm(&se[i * outs], outs, opt.norm) / double(m);
      }
    }
  };
  ShapleyResult r;
  if (allExact) {
    estimate();
    r = sampled(values, errors, ev.evaluations, true);
  } else {
    Rng rng(opt.seed, 0x5356);
    const Stop stop{opt, m};
    const size_t perRound = std::max<size_t>(m, opt.batch);
    std::vector<int> idx(n);
    std::vector<double> v(outs);
    uint64_t samples = 0;
    for (bool converged = false;;) {
      std::vector<uint64_t> masks(perRound);
      std::vector<size_t> vecOf(perRound);
      in.assign(perRound * n, 0.0f);
      for (size_t q = 0; q < perRound; ++q) {
        const size_t k = size_t((samples + q) % m);
        const size_t s = lo + size_t(rng.uniformInt(0, int(hi - lo)));
        std::iota(idx.begin(), idx.end(), 0);
        uint64_t mask = 0;
        for (size_t a = 0; a < s; ++a) {
          std::swap(idx[a], idx[a + size_t(rng.uniformInt(0, int(n - 1 - a)))]);
          mask |= uint64_t(1) << idx[a];
        }
        masks[q] = mask;
        vecOf[q] = k;
        const float* zk = z.data() + k * n;
        for (size_t b = 0; b < n; ++b)
          if ((mask >> b) & 1) in[q * n + b] = zk[b];
      }
      ev.run(in, perRound, out);
      for (size_t q = 0; q < perRound; ++q) {
        const size_t k = vecOf[q], s = size_t(__builtin_popcountll(masks[q]));
        // The residual of the control variate: v(S) - d(0) - sum_{l in S} a_l.
        for (size_t o = 0; o < outs; ++o) v[o] = double(out[q * outs + o]) - dEmpty[k * outs + o];
        for (size_t l = 0; l < n; ++l)
          if ((masks[q] >> l) & 1)
            for (size_t o = 0; o < outs; ++o) v[o] -= additive[(k * n + l) * outs + o];
        for (size_t i = 0; i < n; ++i) {
          const bool inS = (masks[q] >> i) & 1;
          const size_t j = inS ? s - 1 : s;  // plus of stratum s - 1, or minus of stratum s
          if (j < L || j >= n - L) continue;
          const size_t c0 = cell(k, i, j);
          double* s1 = inS ? &pSum[c0 * outs] : &mSum[c0 * outs];
          double* s2 = inS ? &pSq[c0 * outs] : &mSq[c0 * outs];
          ++(inS ? pCount : mCount)[c0];
          for (size_t o = 0; o < outs; ++o) {
            s1[o] += v[o];
            s2[o] += v[o] * v[o];
          }
        }
      }
      samples += perRound;
      estimate();
      // Every latent vector has had samples once `samples` reaches m.
      if (stop.done(values, errors, samples, ev.evaluations, converged)) {
        r = sampled(values, errors, ev.evaluations, converged);
        break;
      }
    }
  }
  r.layers = int(L);
  if (opt.keepPerExample) {
    r.perExample.assign(m * n * outs, 0.0f);
    std::vector<double> phi(n * outs), se(n * outs);
    for (size_t k = 0; k < m; ++k) {
      vectorPhi(k, phi, se);
      for (size_t e = 0; e < n * outs; ++e) r.perExample[k * n * outs + e] = float(phi[e]);
    }
  }
  return r;
}
}  // namespace

const char* methodName(ShapleyMethod m) {
  switch (m) {
    case ShapleyMethod::Exact: return "exact";
    case ShapleyMethod::Permutation: return "permutation";
    case ShapleyMethod::Stratified: return "stratified";
    case ShapleyMethod::Layered: return "layered";
  }
  return "?";
}

ShapleyResult shapleyValues(const BatchDecoder& decoder, const std::vector<float>& latents, size_t m, const ShapleyOptions& options) {
  if (decoder.n == 0 || m == 0 || latents.size() != m * decoder.n)
    throw std::invalid_argument("shapleyValues: expected m x n latent values");
  const auto t0 = std::chrono::steady_clock::now();
  if (options.method == ShapleyMethod::Layered) {
    ShapleyResult r = layered(decoder, latents, m, options);
    finish(r, t0);
    return r;
  }
  const bool signedSampling = options.contribution == Contribution::Signed && options.method != ShapleyMethod::Exact;
  if (signedSampling && options.method == ShapleyMethod::Stratified)
    throw std::invalid_argument("signed contributions are computed by the exact or the permutation method, not stratified");
  ShapleyResult r = signedSampling                                ? permutationSigned(decoder, latents, m, options)
                    : options.method == ShapleyMethod::Exact       ? exact(decoder, latents, m, options)
                    : options.method == ShapleyMethod::Stratified ? stratified(decoder, latents, m, options)
                                                                  : permutation(decoder, latents, m, options);
  finish(r, t0);
  return r;
}

size_t dimensionsCovering(const ShapleyResult& r, double share) {
  for (size_t k = 0; k < r.cumulative.size(); ++k)
    if (r.cumulative[k] >= share - 1e-12) return k + 1;
  return r.cumulative.size();
}

}  // namespace knit
