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
  // The masses of sample()'s two envelope densities, up to their common factors.
  rayleighTail_ = float(-std::expm1(-1.0 / (2 * g_ * g_)));
  rayleighMass_ = float(2 * M_PI * 2 * g_ * g_) * rayleighTail_;
  normalMass_ = float(4 * g_ * std::sqrt(2 * M_PI) * std::erf(1.0 / (std::sqrt(2.0) * g_)));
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

// Visible normals, m ~ D(m) |wi.m| / (2 sigma(wi)) over the sphere, by rejection from an
// envelope that follows them. With u = m.f, m = u f + sqrt(1 - u^2) (cos psi e1 + sin psi e2)
// for e1 the unit part of wi across f (wi = c f + s e1, s = sqrt(1 - c^2)) and e2 = f x e1,
// the area element is du dpsi and
//   wi.m = c u + s sqrt(1 - u^2) cos psi,  |wi.m| <= |c| |u| + s |cos psi|.
// The bound splits into two densities that are sampled exactly: D(u) |u| with psi uniform
// (mass |c| 2 pi 2 g^2 (1 - exp(-1 / (2 g^2))) relative to D's normalization) and D(u) with
// psi ~ |cos psi| (mass 4 s g sqrt(2 pi) erf(1 / (sqrt(2) g))); a draw is kept with
// probability |wi.m| / (|c| |u| + s |cos psi|). The bound is tight where the flakes that wi
// sees are near its own plane, so few draws are refused at any wi, where drawing m from D and
// keeping it with probability |wi.m| refuses most of them for wi along the fiber (the mean of
// |wi.m| there is about g). Then wo is wi mirrored on m (or -m, the same flake).
float FiberMicroflake::sample(const Eigen::Vector3f& wi, const Eigen::Vector3f& f, Rng& rng, Eigen::Vector3f& wo) const {
  const float c = wi.dot(f);
  Eigen::Vector3f e1 = wi - c * f;
  const float s = e1.norm();
  Eigen::Vector3f e2;
  if (s > 1e-6f) {
    e1 /= s;
    e2 = f.cross(e1);
  } else {
    orthonormalBasis(f, e1, e2);
  }
  const float absC = std::abs(c);
  const float g = float(g_);
  const float massAlong = absC * rayleighMass_, massAcross = s * normalMass_;
  const float pAlong = massAlong / (massAlong + massAcross);
  // m.f ~ N(0, g^2) truncated to [-1, 1] (Box-Muller, both deviates used), in single
  // precision, as the rest of the path is.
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
    float u, cosPsi, sinPsi;
    if (rng.uniformF() < pAlong) {
      // |u| with density proportional to exp(-u^2 / (2 g^2)) |u| on [0, 1] (its inverse
      // distribution), a random sign; psi uniform.
      const float x = g * std::sqrt(-2.0f * std::log1p(-rng.uniformF() * rayleighTail_));
      u = rng.uniformF() < 0.5f ? -x : x;
      const float a = float(2 * M_PI) * rng.uniformF();
      cosPsi = std::cos(a);
      sinPsi = std::sin(a);
    } else {
      do u = g * normal(); while (std::abs(u) > 1.0f);
      // psi with density |cos psi| / 4: sin psi uniform on [-1, 1], cos psi of either sign.
      sinPsi = 2 * rng.uniformF() - 1;
      cosPsi = std::sqrt(std::max(0.0f, 1 - sinPsi * sinPsi));
      if (rng.uniformF() < 0.5f) cosPsi = -cosPsi;
    }
    const float r = std::sqrt(std::max(0.0f, 1 - u * u));
    float d = c * u + s * r * cosPsi;
    const float bound = absC * std::abs(u) + s * std::abs(cosPsi);
    if (rng.uniformF() * bound >= std::abs(d)) continue;
    Eigen::Vector3f m = u * f + (r * cosPsi) * e1 + (r * sinPsi) * e2;
    if (d < 0) {
      m = -m;
      d = -d;
    }
    wo = (2 * d * m - wi).normalized();  // mirror reflection on the flake
    return eval(wi, wo, f);  // the same value eval gives for wo, bit for bit
  }
}

}  // namespace knit
