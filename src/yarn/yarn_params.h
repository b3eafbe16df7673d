// Parameters of the procedural yarn of Chapter 5.4 (Table 5.1 / 5.B.1), fiber -> ply -> yarn.
// Lengths in millimeters; pitches are signed (the sign is the twist direction).
#pragma once

#include <cstdint>
#include <vector>

namespace knit {

/// How an instance follows its helix (Fig. 5.4).
enum class HelixMapping {
  LocalFrame,  ///< (c) the seed's mapping: the template is carried in the helix's own frame
  GlobalAxis,  ///< (b) Zhao et al. 2016: shifted orthogonally to the global vertical axis
};

/// Raw-yarn parameters of Table 5.1 (the three-level fiber-ply-yarn model). Flyaways follow
/// in the full model.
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
  uint64_t seed = 1;

  /// Radius of the whole yarn's envelope (mm): ply helix radius plus the ply's long radius.
  double yarnRadius() const { return plyTwistRadius + plyRadiusX; }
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

/// The levels of Alg. 1 for the fiber-ply-yarn model (Table 5.B.1 mapping):
/// level 1 places m fibers on a disc of radius r_x (Eq. 5.3) twisted with pitch alpha;
/// level 2 places n plies, squeezed to r_y / r_x, on a circle of radius R_ply (Eq. 5.2)
/// twisted with pitch alpha_ply.
std::vector<YarnLevel> yarnLevels(const YarnParams& p);

}  // namespace knit
