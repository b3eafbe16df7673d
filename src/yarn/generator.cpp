#include "yarn/generator.h"

#include <cmath>

#include "core/random.h"
#include "yarn/flyaways.h"

namespace knit {
namespace {

using Vec3 = Eigen::Vector3d;

/// Instance start positions of one level: Eq. 5.2 (circle) or Eq. 5.3 (disc), with jitter
/// j_xy * R * (1, 1)^T (one normal deviate per position, as the equations write it).
std::vector<Eigen::Vector2d> instancePositions(const YarnLevel& lv, Rng& rng) {
  std::vector<Eigen::Vector2d> P;
  P.reserve(lv.count);
  for (int i = 0; i < lv.count; ++i) {
    double r, theta;
    if (lv.disc) {  // Eq. 5.3
      r = lv.radius * std::pow(double(i), 0.3) / std::pow(double(lv.count), 0.3);
      theta = 2.0 * M_PI * 0.137 * i;
    } else {  // Eq. 5.2
      r = lv.count == 1 ? 0.0 : lv.radius;
      theta = 2.0 * M_PI * double(i) / lv.count;
    }
    double jitter = lv.jitterXY * rng.normal();
    P.emplace_back(r * std::sin(theta) + jitter, r * std::cos(theta) + jitter);
  }
  return P;
}

/// sin and cos of the helix phase 2 pi z / alpha_h at every template vertex: the same for
/// all N instances of a level, so computed once.
using PhaseTable = std::vector<std::vector<std::pair<double, double>>>;
PhaseTable helixPhases(const FiberSet& tmpl, const YarnLevel& lv) {
  PhaseTable t(tmpl.size());
  for (size_t f = 0; f < tmpl.size(); ++f) {
    t[f].resize(tmpl[f].points.size());
    for (size_t i = 0; i < tmpl[f].points.size(); ++i) {
      double phi = lv.pitch != 0.0 ? 2.0 * M_PI * tmpl[f].points[i].z() / lv.pitch : 0.0;
      ::sincos(phi, &t[f][i].first, &t[f][i].second);
    }
  }
  return t;
}

/// One instance of the template following the helix at start position p (Eq. 5.4-5.7).
void twistInstance(const FiberSet& tmpl, const PhaseTable& phases, const YarnLevel& lv, const Eigen::Vector2d& p,
                   HelixMapping mapping, Rng& rng, FiberSet& out) {
  // Eq. 5.4: theta_0 is the angle of p in the (sin, cos) convention of Eq. 5.2/5.7, so the
  // 0th helix vertex coincides with p.
  const double theta0 = std::atan2(p.x(), p.y());
  const double rh = p.norm();  // Eq. 5.5
  const double Rh = rng.normal();  // drawn once per helix (Eq. 5.6)
  const double migAmp = lv.migration * std::max(0.0, Rh);
  const bool twisted = lv.pitch != 0.0;
  const double dTheta = twisted ? 2.0 * M_PI / lv.pitch : 0.0;  // d theta / dz
  // Rotation of the template so its short (x) axis points to the centre, at z = 0.
  const Vec3 u0(std::sin(theta0), std::cos(theta0), 0), v0(std::cos(theta0), -std::sin(theta0), 0);

  // Without migration the tilted frame is the same for every height up to the rotation
  // about the axis: T = (r_h theta' v + z) / n, x axis u, y axis u x T = (v - r_h theta' z) / n.
  const bool local = mapping == HelixMapping::LocalFrame && rh > 0 && twisted;
  const double slope = rh * dTheta, invN = 1.0 / std::sqrt(1.0 + slope * slope);

  const double sin0 = std::sin(theta0), cos0 = std::cos(theta0);
  for (size_t fi = 0; fi < tmpl.size(); ++fi) {
    const Fiber& f = tmpl[fi];
    Fiber g;
    g.radiusX = f.radiusX;
    g.radiusY = f.radiusY;
    g.points.reserve(f.points.size());
    for (size_t vi = 0; vi < f.points.size(); ++vi) {
      const auto& q = f.points[vi];
      const double x = q.x() * lv.ellipseRatio, y = q.y(), z = q.z();
      const double phase = twisted ? z / lv.pitch : 0.0;  // i / H
      // Eq. 5.4: theta = theta_0 + 2 pi i / H, by the angle-sum identities.
      const auto [sinP, cosP] = phases[fi][vi];
      const double sinT = sin0 * cosP + cos0 * sinP, cosT = cos0 * cosP - sin0 * sinP;
      const Vec3 u(sinT, cosT, 0), v(cosT, -sinT, 0);
      // Eq. 5.6: fiber migration, a height-dependent scale of the helix radius.
      double s = 1.0, ds = 0.0;
      if (migAmp > 0 && twisted) {
        double sm, cm;
        ::sincos(2.0 * Rh + 2.0 * M_PI * phase * Rh, &sm, &cm);
        s = 1.0 + migAmp * cm;
        ds = -migAmp * sm * 2.0 * M_PI * Rh / lv.pitch;
      }
      // Eq. 5.7: helix vertex with axial jitter j_z * R_i.
      Vec3 c = rh * s * u;
      c.z() = lv.jitterZ > 0 ? z + lv.jitterZ * rng.normal() : z;
      Vec3 offU = twisted ? u : u0, offV = twisted ? v : v0;
      if (local) {
        // Fig. 5.4c: carry the cross-section in the helix's local frame: the frame's axis is
        // the helix tangent T, its x axis the radial direction made perpendicular to T, so a
        // ply's cross-section stays perpendicular to its own path (without migration u is
        // already perpendicular to T and this is the rotation taking z onto T).
        if (ds == 0.0) {
          offV = Vec3(v.x() * invN, v.y() * invN, -slope * invN);
        } else {
          const Vec3 T = (rh * ds * u + rh * s * dTheta * v + Vec3::UnitZ()).normalized();
          offU = (u - u.dot(T) * T).normalized();
          offV = offU.cross(T);
        }
      }
      const Vec3 pt = c + x * offU + y * offV;
      g.points.emplace_back(float(pt.x()), float(pt.y()), float(pt.z()));
    }
    out.push_back(std::move(g));
  }
}

}  // namespace

FiberSet buildLevels(const std::vector<YarnLevel>& levels, double lengthMm, double alphaF,
                     HelixMapping mapping, float tx, float ty, uint64_t seed) {
  // Level 0: a straight polyline with vertex spacing alpha_f (Eq. 5.1).
  FiberSet tmpl(1);
  const int K = std::max(2, int(std::ceil(lengthMm / alphaF)) + 1);
  tmpl[0].radiusX = tx;
  tmpl[0].radiusY = ty;
  tmpl[0].points.reserve(K);
  for (int i = 0; i < K; ++i)
    tmpl[0].points.emplace_back(0.f, 0.f, float(std::min(i * alphaF, lengthMm)));

  // Levels 1..L (Alg. 1): N instances of the level below, each squeezed, rotated, moved to
  // its start position and twisted along its helix.
  for (size_t l = 0; l < levels.size(); ++l) {
    const YarnLevel& lv = levels[l];
    Rng placement(deriveSeed(seed, 1000003ull * (l + 1)));
    auto P = instancePositions(lv, placement);
    const PhaseTable phases = helixPhases(tmpl, lv);
    FiberSet out;
    out.reserve(tmpl.size() * P.size());
    for (size_t i = 0; i < P.size(); ++i) {
      Rng rng(deriveSeed(seed, 1000003ull * (l + 1) + i + 1));
      twistInstance(tmpl, phases, lv, P[i], mapping, rng, out);
    }
    tmpl = std::move(out);
  }
  return tmpl;
}

FiberSet generateRawYarn(const YarnParams& params, double lengthMm, uint64_t seed) {
  return buildLevels(yarnLevels(params), lengthMm, params.vertexSpacing(), params.mapping,
                     float(params.fiberRadiusX), float(params.fiberRadiusY), seed);
}

FiberSet generateYarn(const YarnParams& params, double lengthMm, uint64_t seed, FlyawayStats* stats) {
  FiberSet fibers = generateRawYarn(params, lengthMm, seed);
  Rng rng(deriveSeed(seed, 0xF1A7A4A5ull));
  FlyawayStats st = addFlyaways(fibers, params.flyaways, flyawayCountFor(params.flyaways, lengthMm, rng), rng);
  if (stats) *stats = st;
  return fibers;
}

}  // namespace knit
