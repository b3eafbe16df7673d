#include "render/phase/fiber_microflake.h"

#include <algorithm>
#include <cmath>

namespace knit {

namespace {
constexpr int kTable = 257;

/// Integral over phi in [0, 2pi) of |A + B cos(phi)|, B >= 0.
double absCosIntegral(double A, double B) {
  if (B <= std::abs(A)) return 2 * M_PI * std::abs(A);
  double phi0 = std::acos(-A / B);
  return 4 * A * phi0 + 4 * B * std::sqrt(std::max(0.0, 1 - A * A / (B * B))) - 2 * M_PI * A;
}
}  // namespace

FiberMicroflake::FiberMicroflake(double roughness) : g_(roughness) {
  norm_ = 1.0 / (std::pow(2 * M_PI, 1.5) * g_ * std::erf(1.0 / (std::sqrt(2.0) * g_)));
  normF_ = float(norm_);
  expScaleF_ = float(-1.0 / (2 * g_ * g_));
  // sigma(w) = 1/2 integral |w.m| D(m) dm; with u = m.f and phi around f:
  // w.m = c u + s sqrt(1 - u^2) cos(phi), c = |w.f|, s = sqrt(1 - c^2).
  table_.resize(kTable);
  const int n = 4000;  // Simpson intervals over u in [-1, 1]
  for (int k = 0; k < kTable; ++k) {
    double c = double(k) / (kTable - 1), s = std::sqrt(std::max(0.0, 1 - c * c));
    double sum = 0;
    for (int i = 0; i <= n; ++i) {
      double u = -1 + 2.0 * i / n;
      double w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
      sum += w * D(u) * absCosIntegral(c * u, s * std::sqrt(std::max(0.0, 1 - u * u)));
    }
    table_[k] = float(0.5 * sum * (2.0 / n) / 3.0);
  }
}

double FiberMicroflake::D(double cosMF) const { return norm_ * std::exp(-cosMF * cosMF / (2 * g_ * g_)); }

float FiberMicroflake::sigma(float absCosWF) const {
  float x = std::clamp(absCosWF, 0.0f, 1.0f) * (kTable - 1);
  int i = std::min(int(x), kTable - 2);
  float t = x - i;
  return table_[i] * (1 - t) + table_[i + 1] * t;
}

float FiberMicroflake::eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, const Eigen::Vector3f& f) const {
  Eigen::Vector3f h = wi + wo;
  float len = h.norm();
  if (len < 1e-7f) return 0;
  h /= len;
  const float c = h.dot(f);
  return normF_ * std::exp(c * c * expScaleF_) / (4.0f * sigma(std::abs(wi.dot(f))));
}

float FiberMicroflake::sample(const Eigen::Vector3f& wi, const Eigen::Vector3f& f, Rng& rng, Eigen::Vector3f& wo) const {
  Eigen::Vector3f t, b;
  orthonormalBasis(f, t, b);
  // Visible normals: m ~ D(m) |wi.m| by drawing m ~ D and accepting with probability |wi.m|.
  // m.f ~ N(0, g^2) truncated to [-1, 1] (Box-Muller, both deviates used), its azimuth about
  // f uniform; in single precision, as the rest of the path is.
  const float g = float(g_);
  float spare = 0;
  bool hasSpare = false;
  auto normal = [&]() -> float {
    if (hasSpare) {
      hasSpare = false;
      return spare;
    }
    const float u1 = 1.0f - rng.uniformF(), u2 = rng.uniformF();  // u1 in (0, 1]
    const float r = std::sqrt(-2.0f * std::log(u1)), a = float(2 * M_PI) * u2;
    spare = r * std::sin(a);
    hasSpare = true;
    return r * std::cos(a);
  };
  for (;;) {
    float u;
    do u = g * normal(); while (std::abs(u) > 1.0f);
    const float phi = float(2 * M_PI) * rng.uniformF();
    const float r = std::sqrt(std::max(0.0f, 1 - u * u));
    Eigen::Vector3f m = u * f + (r * std::cos(phi)) * t + (r * std::sin(phi)) * b;
    float c = wi.dot(m);
    if (rng.uniformF() >= std::abs(c)) continue;
    if (c < 0) { m = -m; c = -c; }
    wo = (2 * c * m - wi).normalized();  // mirror reflection on the flake
    return eval(wi, wo, f);
  }
}

}  // namespace knit
