// The yarn parameter sampler of Appendix 5.B (Eq. 5.13-5.28), which made the synthetic
// training database of the seed's networks.
#pragma once

#include "core/random.h"
#include "yarn/yarn_params.h"

namespace knit {

/// Draws one parameter set: t_y, t_x (Eq. 5.13-5.14), n in [2, 6], m in [40, 200], r_frac by
/// ply count (Eq. 5.15-5.17), the ply and yarn area fractions (Eq. 5.19, 5.23), the helix
/// angles gamma_ply and gamma (Eq. 5.24-5.25), then r_x, r_y (Eq. 5.20-5.21), R_ply, alpha_ply
/// and alpha (Eq. 5.26-5.28, opposite twist signs); flyaway parameters, j and j_xy uniformly in
/// their Table 5.B.1 intervals. Draws whose derived values fall outside Table 5.B.1 are
/// redrawn, so every set lies in the database's ranges. The returned set's seed is `seed`.
YarnParams sampleYarnParams(uint64_t seed);

}  // namespace knit
