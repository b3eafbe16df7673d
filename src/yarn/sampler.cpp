#include "yarn/sampler.h"

#include <cmath>
#include <stdexcept>

namespace knit {

namespace {
double deg(double d) { return d * M_PI / 180.0; }
}  // namespace

YarnParams sampleYarnParams(uint64_t seed) {
  Rng rng(seed, 0x5A3B1E5ull);
  for (int attempt = 0; attempt < 10000; ++attempt) {
    YarnParams p;
    p.seed = seed;
    // Fiber thickness (Eq. 5.13-5.14); t_x capped at Table 5.B.1's 0.02.
    p.fiberRadiusY = rng.uniform(0.006, 0.01);
    p.fiberRadiusX = rng.uniform(p.fiberRadiusY, std::min(2.5 * p.fiberRadiusY, 0.02));
    p.plyCount = rng.uniformInt(2, 6);
    p.fibersPerPly = rng.uniformInt(40, 200);
    // Ply squeeze r_frac = r_y / r_x by ply count (Eq. 5.15-5.17).
    double rFrac = p.plyCount == 2 ? rng.uniform(0.67, 0.9) : p.plyCount == 3 ? rng.uniform(0.72, 0.91) : rng.uniform(0.85, 0.95);
    // Fiber density in a ply (Eq. 5.18-5.19), giving r_x and r_y (Eq. 5.20-5.21).
    double areaPly = rng.uniform(0.035, 0.215);
    p.plyRadiusX = std::sqrt(p.fibersPerPly * p.fiberRadiusX * p.fiberRadiusY / (areaPly * rFrac));
    p.plyRadiusY = rFrac * p.plyRadiusX;
    // Ply density in the yarn (Eq. 5.22-5.23) and the helix angles (Eq. 5.24-5.25).
    double areaYarn = rng.uniform(0.55, 0.82);
    double gammaPly = deg(rng.uniform(50, 80)), gamma = deg(rng.uniform(50, 80));
    // Eq. 5.26: the yarn radius that holds n plies, whose cross-section a plane across the
    // yarn cuts is stretched by 1 / sin(gamma_ply), at area fraction area_yarn, less one ply's
    // short radius. Read with the square root over the first term only, the one reading that
    // is a length.
    double rxs = p.plyRadiusX / std::sin(gammaPly);
    p.plyTwistRadius = std::sqrt(p.plyCount * rFrac * rxs * rxs / areaYarn) - rFrac * rxs;
    p.plyPitch = 2 * M_PI * p.plyTwistRadius * std::tan(gammaPly);  // Eq. 5.27
    p.fiberPitch = -2 * M_PI * p.plyRadiusX * std::tan(gamma);      // Eq. 5.28, opposite twist
    // Migration, distribution jitter and flyaways: uniform in Table 5.B.1.
    p.migration = rng.uniform(0, 0.3);
    p.jitterXY = rng.uniform(0, 0.03);
    FlyawayParams& f = p.flyaways;
    f.count = rng.uniformInt(30, 300);
    f.loopProbability = rng.uniform(0.35, 0.65);
    f.hairAngle = rng.uniform(0.050, 1.571);
    f.hairLength = rng.uniform(0.222, 14.5);
    f.squeeze = rng.uniform(0, 1);
    f.loopLength = rng.uniform(0.407, 34.627);
    f.loopDistanceMean = rng.uniform(0.394, 30.469);
    f.loopDistanceStd = rng.uniform(0.007, 5);
    if (checkYarnParams(p).empty()) return p;
  }
  throw std::runtime_error("yarn sampler: no parameter set inside Table 5.B.1 after 10000 draws");
}

}  // namespace knit
