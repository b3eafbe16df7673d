// Where a scene's camera ray through a pixel centre meets the plane z = 0: the closed forms of
// the surface and ground tests are evaluated there.
#pragma once

#include <cmath>

#include "scene/scene.h"

namespace knit {

/// The camera ray through pixel (x + 0.5, y + 0.5) meets the plane z = 0 here (the pinhole
/// model of render/camera.h).
inline Eigen::Vector3d pixelOnPlane(const Scene& s, int x, int y) {
  const CameraSpec& c = s.camera;
  const Eigen::Vector3d fwd = (c.target - c.position).normalized(), right = fwd.cross(c.up).normalized(), up = right.cross(fwd);
  const double t = std::tan(c.fovDeg * M_PI / 360.0);
  const Eigen::Vector3d d = fwd + (2 * (x + 0.5) / c.width - 1) * t * right + (1 - 2 * (y + 0.5) / c.height) * t * up;
  return c.position - c.position.z() / d.z() * d;
}

}  // namespace knit
