// Flyaways (Ch. 5.4.2, Alg. 2, Eq. 5.8): fibers displaced from their place in the yarn, made
// by copying a segment of a raw-yarn fiber and pulling it out as a loop or a hair.
#pragma once

#include "core/random.h"
#include "yarn/fiber.h"
#include "yarn/yarn_params.h"

namespace knit {

enum class FlyawayType { Loop, Hair };

struct FlyawayStats {
  int loops = 0, hairs = 0;
  int rejected = 0;  ///< flyaways given up because no fiber segment was long enough
};

/// Adds `count` flyaways to `fibers` (a straight raw yarn along +z): each one a copy of a
/// fiber segment of the drawn length, found by rejection sampling along connected vertices,
/// then a loop (Eq. 5.8) or a hair (scaled along z by s, rotated by beta about its lowest
/// point). The raw fibers are left as they are; flyaways are appended after them.
FlyawayStats addFlyaways(FiberSet& fibers, const FlyawayParams& params, int count, Rng& rng);

/// The flyaway count for a yarn of the given length: g scaled by length / reference length,
/// the fractional part decided by one random draw.
int flyawayCountFor(const FlyawayParams& params, double lengthMm, Rng& rng);

}  // namespace knit
