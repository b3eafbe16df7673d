// The SGGX distribution with diffuse flakes (Heitz, Dupuy, Crassin, Dachsbacher 2015, Sec. 4.2,
// Eq. 17): each visible flake reflects with a cosine lobe about its normal,
//   f(wi -> wo) = (1/pi) int <wo . m> D_wi(m) dm,  D_wi(m) = <wi . m> D(m) / sigma(wi),
// which has no closed form. Its value is estimated without bias on jittered strata of the
// visible-normal sampler's unit square, and its samples (a visible normal, then the cosine
// lobe about it) follow f exactly; having no pdf, it takes no part in MIS.
#pragma once

#include <Eigen/Core>

#include "core/random.h"
#include "render/phase/sggx.h"

namespace knit {

/// The diffuse SGGX phase function at a scattering point, for that point's S.
struct SggxDiffusePhase {
  Sggx S;

  /// An unbiased estimate of f(wi -> wo) (Sggx::estimateDiffuse); pdf is set to 0: there is
  /// none, so a light reached by sample() is counted by next-event estimation alone.
  float eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, Rng& rng, float& pdf) const {
    pdf = 0;
    return S.estimateDiffuse(wi, wo, rng);
  }
  /// wo distributed as f, with weight 1; returns 0, the pdf being unknown.
  float sample(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const {
    S.sampleDiffuse(wi, rng, wo);
    return 0;
  }
};

}  // namespace knit
