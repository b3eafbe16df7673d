// Parameters of the procedural yarn of Chapter 5.4 (Table 5.1 / 5.B.1): fiber -> ply -> yarn,
// optionally -> cord (a fourth level of several yarns), plus flyaways (Alg. 2).
// Lengths in millimeters, angles in radians; pitches are signed (the sign is the twist
// direction).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace knit {

/// How an instance follows its helix (Fig. 5.4).
enum class HelixMapping {
  LocalFrame,  ///< (c) the seed's mapping: the template is carried in the helix's own frame
  GlobalAxis,  ///< (b) Zhao et al. 2016: shifted orthogonally to the global vertical axis
};

/// Flyaway parameters of Alg. 2 (Table 5.1, bottom).
struct FlyawayParams {
  int count = 120;                ///< g: flyaways per reference length of yarn
  double referenceLengthMm = 24;  ///< the yarn length g refers to: what a 2000x600 photo shows
  double loopProbability = 0.5;   ///< p_l: probability that a flyaway is a loop
  double hairAngle = 0.85;        ///< beta: rotation of a hair about its lowest point (rad)
  double hairLength = 2.4;        ///< l_hair: mean hair length (mm); std 0.05
  double squeeze = 0.6;           ///< s: scale of a hair along the yarn axis before rotation
  double loopLength = 4.5;        ///< l_loop: mean loop length (mm); std 0.01
  double loopDistanceMean = 1.0;  ///< d_mean: mean radial scale of a loop (Eq. 5.8)
  double loopDistanceStd = 0.3;   ///< d_std: its standard deviation
};

/// A fourth level (Fig. 5.17 d-e): `count` yarns twisted into a cord.
struct CordParams {
  int count = 1;              ///< yarns in the cord; 1 = no fourth level
  double pitch = 12.0;        ///< pitch of the yarn helix in the cord (mm)
  double twistRadius = 0.6;   ///< radius of the yarn helix in the cord (mm)
};

/// The learnable parameters of Table 5.1 plus the generator's own settings.
struct YarnParams {
  int plyCount = 3;            ///< n: plies in the yarn
  int fibersPerPly = 64;       ///< m: fibers in each ply
  double fiberRadiusX = 0.012; ///< t_x: fiber ellipse radius (mm)
  double fiberRadiusY = 0.008; ///< t_y: fiber ellipse radius (mm)
  double fiberPitch = -2.6;    ///< alpha: pitch of the fiber helix inside a ply (mm)
  double plyRadiusX = 0.30;    ///< r_x: long radius of the ply ellipse (mm)
  double plyRadiusY = 0.25;    ///< r_y: short radius of the ply ellipse (mm)
  double plyPitch = 4.8;       ///< alpha_ply: pitch of the ply helix in the yarn (mm)
  double plyTwistRadius = 0.38;///< R_ply: radius of the ply helix in the yarn (mm)
  double migration = 0.15;     ///< j: radial fiber migration amplitude (Eq. 5.6)
  double jitterZ = 0.005;      ///< j_z: jitter of fiber vertices along the axis (mm)
  double jitterXY = 0.015;     ///< j_xy: jitter of fiber start positions (mm)
  int helixResolution = 24;    ///< H: vertices per helix turn
  HelixMapping mapping = HelixMapping::LocalFrame;
  FlyawayParams flyaways;
  CordParams cord;
  uint64_t seed = 1;

  /// Radius of the raw yarn's envelope (mm): ply helix radius plus the ply's long radius,
  /// and for a cord the yarn helix radius on top.
  double yarnRadius() const;
  /// Vertex spacing alpha_f of the level-0 line (Eq. 5.1), fine enough for every helix.
  double vertexSpacing() const;
};

/// One level of Alg. 1: how N instances of the level below are placed and twisted.
struct YarnLevel {
  int count = 1;             ///< N instances
  double radius = 0;         ///< r: radius of the instance positions (mm)
  bool disc = false;         ///< Eq. 5.3 (disc) instead of Eq. 5.2 (circle)
  double jitterXY = 0;       ///< j_xy (mm)
  double ellipseRatio = 1;   ///< e: x scale of the template before placement
  double pitch = 0;          ///< alpha_h: helix pitch (mm, signed)
  double migration = 0;      ///< j: amplitude of the fiber migration s_i (Eq. 5.6)
  double jitterZ = 0;        ///< j_z (mm)
};

/// The levels of Alg. 1 (Table 5.B.1 mapping): level 1 places m fibers on a disc of radius
/// r_x (Eq. 5.3) twisted with pitch alpha; level 2 places n plies, squeezed to r_y / r_x, on a
/// circle of radius R_ply (Eq. 5.2) twisted with pitch alpha_ply; level 3, for a cord, places
/// the yarns on a circle of the cord's twist radius.
std::vector<YarnLevel> yarnLevels(const YarnParams& p);

/// A problem with a parameter: `key` is its JSON key (see docs/yarn-format.md).
struct ParamIssue {
  std::string key;
  std::string message;
  bool fatal;  ///< impossible (an error) rather than outside the Table 5.B.1 interval (a warning)
};

/// Checks every parameter: impossible values are fatal; values outside the intervals of
/// Table 5.B.1 (the synthetic database's range) are warnings.
std::vector<ParamIssue> checkYarnParams(const YarnParams& p);

/// The Table 5.B.1 interval of a learnable parameter, by JSON key; false if it has none.
bool tableInterval(const std::string& key, double& lo, double& hi);

}  // namespace knit
