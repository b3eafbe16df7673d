// The sphere light: its intersection and the cone sampling of the directions it subtends (pbrt-v4
// Sphere::Sample); suns and the environment need no object of their own (LightSpec). Internal to
// the renderer.
#pragma once

#include <algorithm>

#include "render/frame.h"
#include "render/ray.h"
#include "render/render_spec.h"

namespace knit::transport {

/// Sphere light: uniform cone sampling of the directions it subtends (pbrt-v4 Sphere::Sample).
struct SphereLight {
  Vec3 c;
  float r;
  Rgb L;
  bool intersect(const Ray& ray, float& t) const {
    // The discriminant as r^2 - |oc - (oc . d) d|^2 (pbrt-v4's Sphere::BasicIntersect), not
    // b^2 - (|oc|^2 - r^2), which cancels in float when the ray starts far from a small sphere.
    Vec3 oc = ray.o - c;
    float b = oc.dot(ray.d), disc = r * r - (oc - b * ray.d).squaredNorm();
    if (disc < 0) return false;
    float s = std::sqrt(disc), t0 = -b - s, t1 = -b + s;
    t = t0 > 1e-4f ? t0 : (t1 > 1e-4f ? t1 : kInf);
    return t < kInf;
  }
  /// 1 - cos(theta_max) of the cone the sphere subtends from x, written sin^2 / (1 + cos) so
  /// that it keeps its precision where the sphere is small or far (1 - cos itself cancels to
  /// 0 in float below about 0.03 degrees, and the pdf would be infinite); 2, the whole sphere
  /// of directions, from inside.
  float oneMinusCosMax(const Vec3& x) const {
    const float d2 = (x - c).squaredNorm();
    if (d2 <= r * r) return 2.f;
    const float sin2 = r * r / d2;
    return sin2 / (1 + std::sqrt(std::max(0.f, 1 - sin2)));
  }
  float pdf(const Vec3& x) const {
    const float omc = oneMinusCosMax(x);
    return omc >= 2.f ? kInv4Pi : float(1.0 / (2 * M_PI * omc));
  }
  /// Direction toward the sphere and the distance to its surface.
  float sample(const Vec3& x, Rng& rng, Vec3& wl, float& dist) const {
    Vec3 axis = (c - x).normalized(), t, b;
    orthonormalBasis(axis, t, b);
    // 1 - cos(theta) uniform in [0, 1 - cos(theta_max)], and sin^2 = (1 - cos)(1 + cos).
    const float omcT = rng.uniformF() * oneMinusCosMax(x);
    const float cosT = 1 - omcT, sinT = std::sqrt(std::max(0.f, omcT * (2 - omcT)));
    float phi = float(2 * M_PI) * rng.uniformF();
    wl = (cosT * axis + sinT * std::cos(phi) * t + sinT * std::sin(phi) * b).normalized();
    Ray ray{x, wl};
    if (!intersect(ray, dist)) dist = (c - x).norm();
    return pdf(x);
  }
};

}  // namespace knit::transport
