#include "yarn/yarn_params.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <utility>

namespace knit {

double YarnParams::yarnRadius() const {
  double r = plyTwistRadius + plyRadiusX;
  return cord.count > 1 ? r + cord.twistRadius : r;
}

double YarnParams::vertexSpacing() const {
  double shortest = std::min(std::abs(fiberPitch), std::abs(plyPitch));
  if (cord.count > 1) shortest = std::min(shortest, std::abs(cord.pitch));
  if (shortest == 0) shortest = std::max(std::abs(fiberPitch), std::abs(plyPitch));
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
  std::vector<YarnLevel> levels{ply, yarn};

  if (p.cord.count > 1) {
    YarnLevel cord;
    cord.count = p.cord.count;
    cord.radius = p.cord.twistRadius;
    cord.pitch = p.cord.pitch;
    levels.push_back(cord);
  }
  return levels;
}

bool tableInterval(const std::string& key, double& lo, double& hi) {
  // Table 5.B.1. Its t_x and t_y rows are read as Eq. 5.13-5.14 and Table 5.A.1 assign them
  // (t_y in [0.006, 0.01], the larger t_x up to 0.02).
  static const std::map<std::string, std::pair<double, double>> t = {
      {"fibers_per_ply", {20, 200}},        {"fiber_radius_x_mm", {0.006, 0.02}},
      {"fiber_radius_y_mm", {0.006, 0.01}}, {"fiber_pitch_mm", {-25.778, -0.476}},
      {"ply_count", {2, 6}},                {"ply_radius_x_mm", {0.029, 0.789}},
      {"ply_radius_y_mm", {0.042, 0.830}},  {"ply_pitch_mm", {0.639, 31.655}},
      {"ply_twist_radius_mm", {0.053, 1.486}}, {"migration", {0, 0.3}},
      {"jitter_xy_mm", {0, 0.03}},          {"flyaway_count", {30, 300}},
      {"loop_probability", {0.35, 0.65}},   {"hair_angle_rad", {0.050, 1.571}},
      {"hair_length_mm", {0.222, 14.5}},    {"hair_squeeze", {0, 1}},
      {"loop_length_mm", {0.407, 34.627}},  {"loop_distance_mean", {0.394, 30.469}},
      {"loop_distance_std", {0.007, 5}},
  };
  auto it = t.find(key);
  if (it == t.end()) return false;
  lo = it->second.first;
  hi = it->second.second;
  return true;
}

std::vector<ParamIssue> checkYarnParams(const YarnParams& p) {
  std::vector<ParamIssue> out;
  auto fatal = [&](const char* key, bool bad, const std::string& msg) {
    if (bad) out.push_back({key, msg, true});
  };
  fatal("ply_count", p.plyCount < 1, "expected at least one ply");
  fatal("fibers_per_ply", p.fibersPerPly < 1, "expected at least one fiber per ply");
  fatal("fiber_radius_x_mm", !(p.fiberRadiusX > 0), "expected a positive fiber radius");
  fatal("fiber_radius_y_mm", !(p.fiberRadiusY > 0), "expected a positive fiber radius");
  fatal("ply_radius_x_mm", !(p.plyRadiusX > 0), "expected a positive ply radius");
  fatal("ply_radius_y_mm", !(p.plyRadiusY > 0), "expected a positive ply radius");
  fatal("ply_twist_radius_mm", !(p.plyTwistRadius >= 0), "expected a non-negative radius");
  fatal("ply_pitch_mm", p.fiberPitch == 0 && p.plyPitch == 0, "expected a non-zero pitch for the fiber or the ply helix");
  fatal("migration", !(p.migration >= 0), "expected a non-negative migration amplitude");
  fatal("jitter_z_mm", !(p.jitterZ >= 0), "expected a non-negative jitter");
  fatal("jitter_xy_mm", !(p.jitterXY >= 0), "expected a non-negative jitter");
  fatal("helix_resolution", p.helixResolution < 4, "expected at least 4 vertices per turn");
  fatal("flyaway_count", p.flyaways.count < 0, "expected a non-negative flyaway count");
  fatal("flyaway_reference_length_mm", !(p.flyaways.referenceLengthMm > 0), "expected a positive length");
  fatal("loop_probability", !(p.flyaways.loopProbability >= 0 && p.flyaways.loopProbability <= 1), "expected a probability in [0, 1]");
  fatal("hair_length_mm", !(p.flyaways.hairLength > 0), "expected a positive length");
  fatal("loop_length_mm", !(p.flyaways.loopLength > 0), "expected a positive length");
  fatal("hair_squeeze", !(p.flyaways.squeeze >= 0), "expected a non-negative scale");
  fatal("loop_distance_std", !(p.flyaways.loopDistanceStd >= 0), "expected a non-negative standard deviation");
  fatal("cord_count", p.cord.count < 1, "expected at least one yarn in the cord");
  fatal("cord_pitch_mm", p.cord.count > 1 && p.cord.pitch == 0, "expected a non-zero cord pitch");
  fatal("cord_twist_radius_mm", !(p.cord.twistRadius >= 0), "expected a non-negative radius");

  const std::pair<const char*, double> learnable[] = {
      {"fibers_per_ply", p.fibersPerPly},         {"fiber_radius_x_mm", p.fiberRadiusX},
      {"fiber_radius_y_mm", p.fiberRadiusY},      {"fiber_pitch_mm", p.fiberPitch},
      {"ply_count", p.plyCount},                  {"ply_radius_x_mm", p.plyRadiusX},
      {"ply_radius_y_mm", p.plyRadiusY},          {"ply_pitch_mm", p.plyPitch},
      {"ply_twist_radius_mm", p.plyTwistRadius},  {"migration", p.migration},
      {"jitter_xy_mm", p.jitterXY},               {"flyaway_count", p.flyaways.count},
      {"loop_probability", p.flyaways.loopProbability}, {"hair_angle_rad", p.flyaways.hairAngle},
      {"hair_length_mm", p.flyaways.hairLength},  {"hair_squeeze", p.flyaways.squeeze},
      {"loop_length_mm", p.flyaways.loopLength},  {"loop_distance_mean", p.flyaways.loopDistanceMean},
      {"loop_distance_std", p.flyaways.loopDistanceStd},
  };
  for (const auto& [key, v] : learnable) {
    double lo, hi;
    if (tableInterval(key, lo, hi) && (v < lo || v > hi)) {
      std::ostringstream os;
      os << v << " is outside the interval [" << lo << ", " << hi << "] of Table 5.B.1";
      out.push_back({key, os.str(), false});
    }
  }
  return out;
}

}  // namespace knit
