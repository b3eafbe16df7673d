// The recursive hierarchical yarn generator of Chapter 5.4.1 (Alg. 1, Eq. 5.1-5.7).
#pragma once

#include <vector>

#include "yarn/fiber.h"
#include "yarn/yarn_params.h"

namespace knit {

struct FlyawayStats;

/// Builds a straight raw yarn (Alg. 1) of the given axial length (mm) along +z, starting at
/// z = 0, centered on the z axis. Every random choice comes from `seed`.
FiberSet generateRawYarn(const YarnParams& params, double lengthMm, uint64_t seed);

/// The raw yarn plus its flyaways (Alg. 2): g flyaways per reference length, appended after
/// the raw fibers.
FiberSet generateYarn(const YarnParams& params, double lengthMm, uint64_t seed, FlyawayStats* stats = nullptr);

/// Alg. 1 over explicit levels (any depth): level 0 is a straight line with vertex spacing
/// alphaF (Eq. 5.1); each entry of `levels` is one more level. Fibers get radii (tx, ty).
FiberSet buildLevels(const std::vector<YarnLevel>& levels, double lengthMm, double alphaF,
                     HelixMapping mapping, float tx, float ty, uint64_t seed);

}  // namespace knit
