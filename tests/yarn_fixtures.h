// Yarn parameters shared by the yarn tests: no random jitter, no migration, no flyaways, so
// that measured pitches and radii are the parameters' own.
#pragma once

#include "yarn/yarn_params.h"

namespace knit {

inline YarnParams regularYarn(int fibersPerPly) {
  YarnParams p;
  p.plyCount = 3;
  p.fibersPerPly = fibersPerPly;
  p.jitterXY = 0;
  p.jitterZ = 0;
  p.migration = 0;
  p.flyaways.count = 0;
  return p;
}

}  // namespace knit
