#include "inference/yarn_labels.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace knit {

namespace {
YarnLabel label(const char* key, const char* symbol, LabelGroup g, bool integer, double (*get)(const YarnParams&),
                void (*set)(YarnParams&, double)) {
  double lo = 0, hi = 0;
  if (!tableInterval(key, lo, hi)) throw std::logic_error(std::string("no Table 5.B.1 interval for ") + key);
  return {key, symbol, g, integer, lo, hi, get, set};
}
}  // namespace

const std::vector<YarnLabel>& yarnLabels() {
  using G = LabelGroup;
  using P = YarnParams;
  static const std::vector<YarnLabel> labels = {
      label("fibers_per_ply", "m", G::Raw, true, [](const P& p) { return double(p.fibersPerPly); },
            [](P& p, double v) { p.fibersPerPly = int(std::lround(v)); }),
      label("fiber_radius_x_mm", "t_x", G::Raw, false, [](const P& p) { return p.fiberRadiusX; },
            [](P& p, double v) { p.fiberRadiusX = v; }),
      label("fiber_radius_y_mm", "t_y", G::Raw, false, [](const P& p) { return p.fiberRadiusY; },
            [](P& p, double v) { p.fiberRadiusY = v; }),
      label("fiber_pitch_mm", "alpha", G::Raw, false, [](const P& p) { return p.fiberPitch; },
            [](P& p, double v) { p.fiberPitch = v; }),
      label("ply_radius_x_mm", "r_x", G::Raw, false, [](const P& p) { return p.plyRadiusX; },
            [](P& p, double v) { p.plyRadiusX = v; }),
      label("ply_radius_y_mm", "r_y", G::Raw, false, [](const P& p) { return p.plyRadiusY; },
            [](P& p, double v) { p.plyRadiusY = v; }),
      label("ply_pitch_mm", "alpha_ply", G::Raw, false, [](const P& p) { return p.plyPitch; },
            [](P& p, double v) { p.plyPitch = v; }),
      label("ply_twist_radius_mm", "R_ply", G::Raw, false, [](const P& p) { return p.plyTwistRadius; },
            [](P& p, double v) { p.plyTwistRadius = v; }),
      label("flyaway_count", "g", G::Flyaway, true, [](const P& p) { return double(p.flyaways.count); },
            [](P& p, double v) { p.flyaways.count = int(std::lround(v)); }),
      label("loop_probability", "p", G::Flyaway, false, [](const P& p) { return p.flyaways.loopProbability; },
            [](P& p, double v) { p.flyaways.loopProbability = v; }),
      label("hair_angle_rad", "beta", G::Flyaway, false, [](const P& p) { return p.flyaways.hairAngle; },
            [](P& p, double v) { p.flyaways.hairAngle = v; }),
      label("hair_length_mm", "l_hair", G::Flyaway, false, [](const P& p) { return p.flyaways.hairLength; },
            [](P& p, double v) { p.flyaways.hairLength = v; }),
      label("hair_squeeze", "s", G::Flyaway, false, [](const P& p) { return p.flyaways.squeeze; },
            [](P& p, double v) { p.flyaways.squeeze = v; }),
      label("loop_length_mm", "l_loop", G::Flyaway, false, [](const P& p) { return p.flyaways.loopLength; },
            [](P& p, double v) { p.flyaways.loopLength = v; }),
      label("loop_distance_mean", "d_mean", G::Flyaway, false, [](const P& p) { return p.flyaways.loopDistanceMean; },
            [](P& p, double v) { p.flyaways.loopDistanceMean = v; }),
      label("loop_distance_std", "d_std", G::Flyaway, false, [](const P& p) { return p.flyaways.loopDistanceStd; },
            [](P& p, double v) { p.flyaways.loopDistanceStd = v; }),
      label("jitter_xy_mm", "j_xy", G::Flyaway, false, [](const P& p) { return p.jitterXY; },
            [](P& p, double v) { p.jitterXY = v; }),
      label("migration", "j", G::Flyaway, false, [](const P& p) { return p.migration; },
            [](P& p, double v) { p.migration = v; }),
  };
  return labels;
}

double normalizeLabel(const YarnLabel& l, double value) { return (value - l.lo) / (l.hi - l.lo); }

const YarnLabel* findLabel(const std::string& key) {
  for (const auto& l : yarnLabels())
    if (key == l.key) return &l;
  return nullptr;
}

double denormalizeLabel(double lo, double hi, double normalized) { return std::clamp(lo + normalized * (hi - lo), lo, hi); }

const char* groupName(LabelGroup g) { return g == LabelGroup::Raw ? "raw" : "flyaway"; }

}  // namespace knit
