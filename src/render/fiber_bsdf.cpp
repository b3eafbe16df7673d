#include "render/fiber_bsdf.h"

#include <algorithm>
#include <cmath>

#include "render/frame.h"

namespace knit {

using Vec3 = Eigen::Vector3f;

float RoughSpecular::D(float c) const {
  if (c <= 0) return 0;
  const float c2 = c * c, tan2 = (1 - c2) / c2, a2 = alpha * alpha;
  return std::exp(-tan2 / a2) / float(M_PI * a2 * c2 * c2);
}

float RoughSpecular::G1(float c) const {
  if (c <= 0) return 0;
  const float tanT = std::sqrt(std::max(0.f, 1 - c * c)) / c;
  if (tanT == 0) return 1;
  const float a = 1 / (alpha * tanT);
  if (a >= 1.6f) return 1;
  return (3.535f * a + 2.181f * a * a) / (1 + 2.276f * a + 2.577f * a * a);
}

float RoughSpecular::eval(const Vec3& n, const Vec3& wi, const Vec3& wo) const {
  const float ci = n.dot(wi), co = n.dot(wo);
  if (ci <= 0 || co <= 0) return 0;
  const Vec3 h = (wi + wo).normalized();
  return D(n.dot(h)) * G1(ci) * G1(co) / (4 * ci);  // f_r |n . wo| = D G / (4 |n.wi| |n.wo|) |n.wo|
}

float RoughSpecular::pdf(const Vec3& n, const Vec3& wi, const Vec3& wo) const {
  if (n.dot(wi) <= 0 || n.dot(wo) <= 0) return 0;
  const Vec3 h = (wi + wo).normalized();
  const float ch = n.dot(h);
  return D(ch) * ch / (4 * std::abs(wo.dot(h)));
}

float RoughSpecular::sample(const Vec3& n, const Vec3& wi, Rng& rng, Vec3& wo, float& pdfOut) const {
  // h from D(h) cos(theta_h): tan^2 theta = -alpha^2 log(1 - u), phi uniform.
  const float u1 = rng.uniformF(), u2 = rng.uniformF();
  const float tan2 = -alpha * alpha * std::log(1 - u1);
  const float cosT = 1 / std::sqrt(1 + tan2), sinT = std::sqrt(std::max(0.f, 1 - cosT * cosT));
  const float phi = float(2 * M_PI) * u2;
  Vec3 t, b;
  orthonormalBasis(n, t, b);
  const Vec3 h = (sinT * std::cos(phi) * t + sinT * std::sin(phi) * b + cosT * n).normalized();
  wo = 2 * wi.dot(h) * h - wi;
  pdfOut = pdf(n, wi, wo);
  if (pdfOut <= 0) return 0;
  return eval(n, wi, wo) / pdfOut;
}

}  // namespace knit
