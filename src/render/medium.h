// The fiber medium as the path tracer sees it: extinction from the voxel grids and the phase
// function's projected area, a 3D DDA over the majorant grid, delta tracking for collisions and
// ratio tracking for transmittance. Internal to the renderer.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "core/random.h"
#include "render/phase/phase.h"
#include "render/ray.h"
#include "render/render_spec.h"
#include "volume/fiber_volume.h"

namespace knit::transport {

// Per thread: the medium's tentative collisions (each a grid lookup) and the sum over them of
// sigma_t / majorant, the chance that a tentative collision is real (RenderStats).
inline thread_local uint64_t tLookups = 0;
inline thread_local double tRealShare = 0;
// Per thread: the majorant cells the DDA has stepped through (RenderStats::majorantSteps).
inline thread_local uint64_t tSteps = 0;

/// The fiber medium: density and direction from the voxel grid, extinction
/// sigma_t(x, w) = k rho(x) sigma(|w . f(x)|) (Jakob et al. 2010, Eq. 5 with fiber flakes).
struct Medium {
  const MajorantGrid& grid;
  float k;
  PhaseFunction phase;
  Rgb albedo;
  float majScale;  // k * sigma_max: majorant per unit of the grid's max density
  Vec3 lo, hi;

  Medium(const MajorantGrid& g, const FiberMaterial& m)
      : grid(g), k(m.extinctionScale), phase(m.phase, m.roughness), albedo(m.albedo), isotropic(m.isotropicExtinction) {
    majScale = k * (isotropic ? phase.mean() : phase.sigmaMax());
    lo = g.origin;
    hi = g.origin + g.cellSize * g.dims.cast<float>();
  }

  /// Clips [t0, t1] to the ray's span inside the majorant grid's box; false if it misses.
  bool clip(const Ray& ray, float& t0, float& t1) const {
    if (grid.maxDensity.empty()) return false;
    for (int a = 0; a < 3; ++a) {
      const float inv = 1.0f / ray.d[a];
      float ta = (lo[a] - ray.o[a]) * inv, tb = (hi[a] - ray.o[a]) * inv;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) return false;
    }
    return true;
  }

  /// 3D DDA over the majorant grid between tMin and tMax; fn(tA, tB, majorant) per cell,
  /// returning false to stop.
  template <class F>
  void march(const Ray& ray, float tMin, float tMax, F&& fn) const {
    float t0 = tMin, t1 = tMax;
    if (!clip(ray, t0, t1)) return;
    const Vec3 g = (ray.at(t0) - lo) / grid.cellSize;
    // Per axis: the cell, its step (+1, -1 or 0), the cell index that ends the walk, the ray
    // parameter of the next boundary, the parameter across one cell and the step in the
    // grid's array. Kept in named scalars rather than arrays indexed by the axis, so that
    // they stay in registers as the loop runs.
    struct Axis {
      int cell, step, end;
      float next, delta;
      ptrdiff_t stride;
    };
    auto axis = [&](int a, ptrdiff_t stride) {
      const int cell = std::clamp(int(std::floor(g[a])), 0, grid.dims[a] - 1);
      const float da = ray.d[a] / grid.cellSize;
      if (da == 0) return Axis{cell, 0, -2, kInf, kInf, 0};
      if (da > 0) return Axis{cell, 1, grid.dims[a], t0 + (cell + 1 - g[a]) / da, 1 / da, stride};
      return Axis{cell, -1, -1, t0 + (cell - g[a]) / da, -1 / da, -stride};
    };
    // The cell's index in the grid's array (x fastest), kept as the walk steps.
    const ptrdiff_t sy = grid.dims[0], sz = ptrdiff_t(grid.dims[0]) * grid.dims[1];
    Axis x = axis(0, 1), y = axis(1, sy), z = axis(2, sz);
    const float* cells = grid.maxDensity.data();
    ptrdiff_t index = x.cell + sy * y.cell + sz * z.cell;
    uint64_t steps = 0;
    auto advance = [&](Axis& w) {
      w.cell += w.step;
      index += w.stride;
      w.next += w.delta;
      return w.cell != w.end;
    };
    for (float t = t0;;) {
      const int a = x.next < y.next ? (x.next < z.next ? 0 : 2) : (y.next < z.next ? 1 : 2);
      const float tBoundary = a == 0 ? x.next : a == 1 ? y.next : z.next;
      const float tNext = std::min(tBoundary, t1);
      const float m = cells[index];
      ++steps;
      if (m > 0 && tNext > t && !fn(t, tNext, m * majScale)) break;
      if (tBoundary >= t1) break;
      t = tBoundary;
      if (!(a == 0 ? advance(x) : a == 1 ? advance(y) : advance(z))) break;
    }
    tSteps += steps;
  }

  bool isotropic;

  /// Whether the ray meets the majorant grid's box between 0 and tMax (else tracking along it
  /// costs nothing and finds no medium).
  bool crosses(const Ray& ray, float tMax) const {
    float t0 = 0, t1 = tMax;
    return clip(ray, t0, t1);
  }

  float sigmaT(FiberVolume::Sampler& vol, const Vec3& p, const Vec3& d, Vec3& fdir) const {
    float rho = vol.lookup(p, fdir);
    if (rho <= 0) return 0.f;
    if (isotropic) return k * rho * phase.mean();
    Eigen::Matrix3f T;
    if (phase.usesDirectionTensor() && vol.directionTensor(p, T)) return k * rho * phase.sigma(d, T);
    return k * rho * phase.sigma(std::abs(d.dot(fdir)));
  }

  /// Null-collision tracking: tentative collisions at rate `maj` within each majorant cell;
  /// fn(t, sigma_t, majorant, fiber direction) returns false to stop. The free path is drawn
  /// as an optical depth tau ~ Exp(1) of the majorant and spent across cells (tau -= maj * dt):
  /// the memoryless exponential makes this the same process as drawing anew in each cell, at
  /// one draw per tentative collision instead of one per collision and cell crossed.
  template <class F>
  void track(FiberVolume::Sampler& vol, const Ray& ray, float tMax, Rng& rng, F&& fn) const {
    Vec3 fdir;
    float tau = -std::log(1 - rng.uniformF());
    uint64_t lookups = 0;
    double realShare = 0;
    march(ray, 0.f, tMax, [&](float a, float b, float maj) {
      for (float t = a;;) {
        // The cell's optical depth left against the free path's (a product: most cells are
        // crossed without a collision, and a division costs more).
        const float depth = (b - t) * maj;
        if (tau >= depth) {
          tau -= depth;
          return true;
        }
        t += tau / maj;
        const float st = sigmaT(vol, ray.at(t), ray.d, fdir);
        ++lookups;
        realShare += st / maj;
        if (!fn(t, st, maj, fdir)) return false;
        tau = -std::log(1 - rng.uniformF());
      }
    });
    tLookups += lookups;
    tRealShare += realShare;
  }

  /// Delta tracking: the first real collision before tMax, if any.
  bool sampleCollision(FiberVolume::Sampler& vol, const Ray& ray, float tMax, Rng& rng, float& tHit, Vec3& fdir) const {
    bool hit = false;
    track(vol, ray, tMax, rng, [&](float t, float st, float maj, const Vec3& dir) {
      if (st <= 0 || rng.uniformF() * maj >= st) return true;
      tHit = t;
      fdir = dir;
      hit = true;
      return false;
    });
    return hit;
  }

  /// Ratio tracking (Novak et al. 2014) with Russian roulette in a weight window: once the
  /// estimate T falls below kShadowWindow it goes on with probability T / kShadowWindow at
  /// kShadowWindow, else ends at 0 (unbiased: the expectation stays T). 1 would be delta
  /// tracking (every real collision ends the ray), 0 plain ratio tracking.
  static constexpr float kShadowWindow = 0.5f;
  float transmittance(FiberVolume::Sampler& vol, const Ray& ray, float tMax, Rng& rng) const {
    float T = 1;
    track(vol, ray, tMax, rng, [&](float, float st, float maj, const Vec3&) {
      T *= 1 - std::min(st / maj, 1.f);
      if (T < kShadowWindow) {
        if (rng.uniformF() * kShadowWindow >= T) {
          T = 0;
          return false;
        }
        T = kShadowWindow;
      }
      return true;
    });
    return T;
  }
};

}  // namespace knit::transport
