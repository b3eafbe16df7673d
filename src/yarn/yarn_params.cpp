#include "yarn/yarn_params.h"

#include <algorithm>
#include <cmath>

namespace knit {

double YarnParams::vertexSpacing() const {
  double shortest = std::min(std::abs(fiberPitch), std::abs(plyPitch));
  return shortest / std::max(helixResolution, 4);
}

std::vector<YarnLevel> yarnLevels(const YarnParams& p) {
  YarnLevel ply;
  ply.count = p.fibersPerPly;
  ply.radius = p.plyRadiusX;
  ply.disc = p.fibersPerPly > 8;
  ply.jitterXY = p.jitterXY;
  ply.pitch = p.fiberPitch;
  ply.migration = p.migration;
  ply.jitterZ = p.jitterZ;

  YarnLevel yarn;
  yarn.count = p.plyCount;
  yarn.radius = p.plyTwistRadius;
  yarn.disc = p.plyCount > 8;
  yarn.ellipseRatio = p.plyRadiusY / p.plyRadiusX;
  yarn.pitch = p.plyPitch;
  return {ply, yarn};
}

}  // namespace knit
