// Likelihood maps of stitch types in a photo of knitted fabric (Trunz et al. 2019, Sec. 4.3):
// one user template per stitch type, matched at every window position of the image.
//  - BBSg: Best-Buddies Similarity (Dekel et al. 2015, Eq. 1-3) between the k x k patches of
//    template and window, with the distance of Eq. 4 (RGB + lambda_G gradient + lambda_L
//    position, lambda_G = 100, lambda_L = 2, k = 3);
//  - BBS: the same without the gradient term (Dekel et al.'s original);
//  - NCC (zero-mean normalized cross-correlation) and SAD (sum of absolute differences), the
//    baselines of Sec. 5, Table 2.
// Images are CV_32FC3 with values in [0, 1].
#pragma once

#include <opencv2/core.hpp>

#include <functional>
#include <string>
#include <vector>

namespace knit {

enum class MatchMethod { BBSg, BBS, NCC, SAD };

/// "bbsg", "bbs", "ncc", "sad"; throws std::invalid_argument for any other name.
MatchMethod matchMethodFromName(const std::string& name);
const char* matchMethodName(MatchMethod m);

struct MatchOptions {
  MatchMethod method = MatchMethod::BBSg;
  int patchSize = 3;       ///< k: side of the patches the point sets are made of (Sec. 4.3)
  float lambdaG = 100.f;   ///< weight of the gradient term of Eq. 4
  float lambdaL = 2.f;     ///< weight of the position term of Eq. 4
  float blurSigma = 3.f;   ///< Gaussian pre-smoothing (pixels) before BBS features: fiber-scale
                           ///< texture and sensor noise would otherwise decide the nearest neighbours
  int threads = 0;         ///< 0: all cores
  /// Asked while a map is computed, from its threads one at a time, about every 50 ms, with
  /// the fraction of the map done; returning false stops the work (likelihoodMap then throws
  /// knit::Cancelled), so an interrupt is honoured within a fraction of a second.
  std::function<bool(double fraction)> progress;
};

/// Similarity of the template `templ` (a rectangle of `image`) with the window of the same size
/// centred at each pixel, as a CV_32F map of the image's size: BBS in [0, 1] (the share of
/// best-buddy pairs), NCC clamped to [0, 1], SAD as 1 - mean absolute difference. Windows are
/// evaluated on the grid of k-pixel steps (BBS, SAD) or at every pixel (NCC) and bilinearly
/// interpolated; pixels whose window leaves the image are 0. The template is trimmed to a
/// multiple of k. Throws knit::Cancelled when options.progress asks it to stop.
cv::Mat likelihoodMap(const cv::Mat& image, const cv::Rect& templ, const MatchOptions& options);

/// BBS of two point sets (Eq. 1-3): rows are points, columns their features, squared Euclidean
/// distance. The count of mutual nearest neighbours divided by min(|P|, |Q|).
double bestBuddiesSimilarity(const cv::Mat& P, const cv::Mat& Q);

/// The per-pixel maximum over the stitch types' maps (Sec. 4.3, Fig. 2): `score` (CV_32F) and
/// `label` (CV_8U, the index of the map that attains it).
struct MergedLikelihood {
  cv::Mat score, label;
};
MergedLikelihood mergeLikelihoods(const std::vector<cv::Mat>& maps);

}  // namespace knit
