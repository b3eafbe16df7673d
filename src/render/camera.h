// The pinhole camera of a scene (render/render_spec.h's CameraSpec): primary rays through pixel
// positions. Internal to the renderer.
#pragma once

#include "render/ray.h"
#include "render/render_spec.h"

namespace knit::transport {

/// Pinhole camera.
struct Camera {
  Vec3 pos, fwd, right, up;
  float tanHalf, aspect;
  int w, h;
  explicit Camera(const CameraSpec& c) {
    pos = c.position.cast<float>();
    fwd = (c.target - c.position).normalized().cast<float>();
    right = fwd.cross(c.up.cast<float>()).normalized();
    up = right.cross(fwd);
    tanHalf = float(std::tan(c.fovDeg * M_PI / 360.0));
    w = c.width;
    h = c.height;
    aspect = float(w) / float(h);
  }
  Ray generate(float px, float py) const {
    float x = (2 * px / w - 1) * tanHalf * aspect, y = (1 - 2 * py / h) * tanHalf;
    return {pos, (fwd + x * right + y * up).normalized()};
  }
};

}  // namespace knit::transport
