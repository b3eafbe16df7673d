// The recursive hierarchical yarn generator of Chapter 5.4.1 (Alg. 1, Eq. 5.1-5.7).
#pragma once

#include <vector>

#include "yarn/fiber.h"
#include "yarn/yarn_params.h"

namespace knit {

/// Builds a straight raw yarn of the given axial length (mm) along +z, starting at z = 0,
/// centered on the z axis. Every random choice comes from `seed`.
FiberSet generateYarn(const YarnParams& params, double lengthMm, uint64_t seed);

/// Alg. 1 over explicit levels (any depth): level 0 is a straight line with vertex spacing
/// alphaF (Eq. 5.1); each entry of `levels` is one more level. Fibers get radii (tx, ty).
FiberSet buildLevels(const std::vector<YarnLevel>& levels, double lengthMm, double alphaF,
                     HelixMapping mapping, float tx, float ty, uint64_t seed);

}  // namespace knit
