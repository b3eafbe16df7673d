// The fiber flakes' visible-normal sampler (FiberMicroflake::sample, a two-part envelope)
// against plain rejection from D (m ~ D, kept with probability |wi.m|, Jakob et al. 2010's
// own route): a two-sample chi-square of their directions in the fiber's frame (40 bins of
// wo.f x 40 of azimuth, bins with more than 10 samples in both together) at lobes of
// 0.05-0.5 and wi from across the fiber to along it, and the time a sample of each (with its
// pdf) over random wi and fibers. Run: build/bench/flake_sampling [--samples N]
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "render/phase/fiber_microflake.h"

using namespace knit;

namespace {

// m ~ D(m) by its Gaussian lobe about the plane across f, kept with probability |wi.m|, then
// wi mirrored on it: the visible normals by rejection.
float rejectionSample(const FiberMicroflake& mf, const Eigen::Vector3f& wi, const Eigen::Vector3f& f, Rng& rng,
                      Eigen::Vector3f& wo) {
  Eigen::Vector3f t, b;
  orthonormalBasis(f, t, b);
  const float g = float(mf.roughness());
  for (;;) {
    float u;
    do {
      const float r = std::sqrt(-2.0f * std::log(1.0f - rng.uniformF()));
      u = g * r * std::cos(float(2 * M_PI) * rng.uniformF());
    } while (std::abs(u) > 1.0f);
    const float phi = float(2 * M_PI) * rng.uniformF(), r = std::sqrt(std::max(0.0f, 1 - u * u));
    Eigen::Vector3f m = u * f + (r * std::cos(phi)) * t + (r * std::sin(phi)) * b;
    float c = wi.dot(m);
    if (rng.uniformF() >= std::abs(c)) continue;
    if (c < 0) {
      m = -m;
      c = -c;
    }
    wo = (2 * c * m - wi).normalized();
    return mf.eval(wi, wo, f);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"flake_sampling: the fiber flakes' sampler against rejection from D"};
  int samples = 4000000;
  app.add_option("--samples", samples, "samples per case")->check(CLI::Range(1000, 1 << 30));
  CLI11_PARSE(app, argc, argv);
  const Eigen::Vector3f f = Eigen::Vector3f(0.2f, 0.3f, 0.93f).normalized();
  Eigen::Vector3f t, b;
  orthonormalBasis(f, t, b);
  const int nt = 40, np = 40;
  auto bin = [&](const Eigen::Vector3f& w) {
    const double ct = std::clamp(double(w.dot(f)), -1.0, 1.0), ph = std::atan2(w.dot(b), w.dot(t)) + M_PI;
    return std::min(nt - 1, int((ct + 1) / 2 * nt)) * np + std::min(np - 1, int(ph / (2 * M_PI) * np));
  };
  std::printf("roughness,wi_dot_f,chi2_per_dof,dof,p\n");
  for (double g : {0.05, 0.1, 0.25, 0.5}) {
    const FiberMicroflake mf(g);
    for (const double along : {0.0, 0.1, 0.72, 0.958, 0.999, 1.0}) {
      const Eigen::Vector3f wi = (float(along) * f + float(std::sqrt(1 - along * along)) * t).normalized();
      std::vector<double> A(nt * np), B(nt * np);
      Rng ra(1, uint64_t(g * 100) * 10 + uint64_t(along * 1000)), rb(2, uint64_t(g * 100) * 10 + uint64_t(along * 1000));
      for (int k = 0; k < samples; ++k) {
        Eigen::Vector3f wo;
        rejectionSample(mf, wi, f, ra, wo);
        A[bin(wo)] += 1;
        mf.sample(wi, f, rb, wo);
        B[bin(wo)] += 1;
      }
      double chi = 0;
      int dof = 0;
      for (int c = 0; c < nt * np; ++c)
        if (A[c] + B[c] > 10) {
          chi += (A[c] - B[c]) * (A[c] - B[c]) / (A[c] + B[c]);
          ++dof;
        }
      // Wilson-Hilferty's normal approximation of the chi-square's upper tail.
      const double z = (std::cbrt(chi / dof) - (1 - 2.0 / (9 * dof))) / std::sqrt(2.0 / (9 * dof));
      std::printf("%.2f,%.3f,%.3f,%d,%.4f\n", g, double(wi.dot(f)), chi / dof, dof, 0.5 * std::erfc(z / std::sqrt(2.0)));
    }
  }
  // Time: random wi and fibers (uniform on the sphere), the roughness of scenes/default.json.
  const FiberMicroflake mf(0.25);
  const int n = 2000000;
  std::vector<Eigen::Vector3f> W(n), F(n);
  Rng r(9);
  auto sphere = [&] {
    const float z = 1 - 2 * r.uniformF(), p = float(2 * M_PI) * r.uniformF(), s = std::sqrt(1 - z * z);
    return Eigen::Vector3f(s * std::cos(p), s * std::sin(p), z);
  };
  for (int i = 0; i < n; ++i) W[i] = sphere(), F[i] = sphere();
  std::printf("sampler,ns_per_sample\n");
  double sum = 0;
  for (int rep = 0; rep < 3; ++rep) {
    Rng ra(3), rb(4);
    Eigen::Vector3f wo;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) sum += rejectionSample(mf, W[i], F[i], ra, wo);
    const auto t1 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) sum += mf.sample(W[i], F[i], rb, wo);
    const auto t2 = std::chrono::steady_clock::now();
    std::printf("rejection from D,%.1f\nenvelope (FiberMicroflake::sample),%.1f\n",
                std::chrono::duration<double>(t1 - t0).count() / n * 1e9, std::chrono::duration<double>(t2 - t1).count() / n * 1e9);
  }
  std::fprintf(stderr, "(checksum %g)\n", sum);
}
