#include "analysis/type_reading.h"

#include <Eigen/Dense>
#include <boost/math/special_functions/gamma.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace knit {

cv::Mat stitchPatches(const std::vector<cv::Point2f>& centres, cv::Size2d extent, const cv::Mat& grey, int samples) {
  CV_Assert(grey.type() == CV_32F && samples > 0);
  const int dim = samples * samples;
  cv::Mat P(int(centres.size()), dim, CV_64F);
  auto at = [&](double x, double y) {
    x = std::clamp(x, 0.0, grey.cols - 1.001), y = std::clamp(y, 0.0, grey.rows - 1.001);
    const int x0 = int(x), y0 = int(y);
    const double fx = x - x0, fy = y - y0;
    const float* r0 = grey.ptr<float>(y0);
    const float* r1 = grey.ptr<float>(y0 + 1);
    return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
  };
  for (int k = 0; k < P.rows; ++k) {
    const cv::Point2f c = centres[size_t(k)];
    double* row = P.ptr<double>(k);
    double mean = 0;
    for (int i = 0; i < samples; ++i)
      for (int j = 0; j < samples; ++j)
        mean += row[i * samples + j] =
            at(c.x + ((j + 0.5) / samples - 0.5) * extent.width, c.y + ((i + 0.5) / samples - 0.5) * extent.height);
    mean /= dim;
    double ss = 0;
    for (int d = 0; d < dim; ++d) row[d] -= mean, ss += row[d] * row[d];
    const double sd = std::sqrt(ss / dim);
    for (int d = 0; d < dim; ++d) row[d] /= sd + 1e-6;
  }
  return P;
}

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using Labels = std::vector<int>;

/// The margin purl - knit (label 1 - label 0) per cell, divided by its standard deviation
/// over the cells (so that the two maps' margins weigh alike); empty where it is flat.
std::vector<double> standardMargin(const std::vector<cv::Rect>& windows, const std::vector<cv::Mat>& maps) {
  std::vector<double> d(windows.size());
  double s = 0, s2 = 0;
  for (size_t k = 0; k < d.size(); ++k) {
    d[k] = cv::mean(maps[1](windows[k]))[0] - cv::mean(maps[0](windows[k]))[0];
    s += d[k], s2 += d[k] * d[k];
  }
  const double n = double(d.size()), var = s2 / n - (s / n) * (s / n);
  if (!(var > 1e-18)) return {};
  const double sd = std::sqrt(var);
  for (double& v : d) v /= sd;
  return d;
}

MatrixXd cellPatches(const StitchGrid& g, const cv::Mat& grey, int samples) {
  const cv::Mat p = stitchPatches(g.centers, cv::Size2d(g.extent.w, g.extent.h), grey, samples);
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(p.ptr<double>(), p.rows, p.cols);
}

/// The within-class covariance of a labelling (ML, over all cells), with a ridge of `ridge`
/// x its mean eigenvalue; false where a class has fewer than `minClass` cells.
bool withinCovariance(const MatrixXd& X, const Labels& y, int minClass, double ridge, MatrixXd& S, VectorXd mean[2], int count[2]) {
  const int n = int(X.rows()), d = int(X.cols());
  for (int c = 0; c < 2; ++c) mean[c] = VectorXd::Zero(d), count[c] = 0;
  for (int k = 0; k < n; ++k) mean[y[size_t(k)]] += X.row(k).transpose(), ++count[y[size_t(k)]];
  if (count[0] < minClass || count[1] < minClass) return false;
  for (int c = 0; c < 2; ++c) mean[c] /= count[c];
  S = MatrixXd::Zero(d, d);
  for (int k = 0; k < n; ++k) {
    const VectorXd r = X.row(k).transpose() - mean[y[size_t(k)]];
    S.noalias() += r * r.transpose();
  }
  S /= n;
  S.diagonal().array() += ridge * S.trace() / d;
  return true;
}

/// Classification EM from `y`: Fisher's discriminant of two classes with one covariance
/// (its log prior ratio included) fitted to the labels, the cells relabelled by its sign,
/// until no label changes. Returns nothing where a class thins out below 3 cells (no
/// covariance to fit); f gets the last discriminant's values.
std::optional<Labels> classificationEm(const MatrixXd& X, Labels y, int iterations, VectorXd& f) {
  MatrixXd S;
  VectorXd mean[2];
  int count[2];
  for (int it = 0; it < iterations; ++it) {
    // The ridge keeps S invertible where components are nearly collinear (the two maps'
    // margins on photos where the maps agree).
    if (!withinCovariance(X, y, 3, 1e-3, S, mean, count)) return std::nullopt;
    const VectorXd w = S.ldlt().solve(mean[1] - mean[0]);
    const double b = -w.dot(mean[0] + mean[1]) / 2 + std::log(double(count[1]) / count[0]);
    f = X * w;
    f.array() += b;
    Labels next(y.size());
    for (size_t k = 0; k < y.size(); ++k) next[k] = f[long(k)] > 0;
    if (next == y) return y;
    y = std::move(next);
  }
  return y;
}

/// The classification log-likelihood of a labelling under two Gaussians with one covariance
/// (the CEM criterion, up to constants): sum_c n_c log(n_c / n) - n/2 log det S.
double classificationLogLikelihood(const MatrixXd& X, const Labels& y) {
  MatrixXd S;
  VectorXd mean[2];
  int count[2];
  if (!withinCovariance(X, y, 1, 1e-6, S, mean, count)) return -std::numeric_limits<double>::infinity();
  const double n = double(X.rows());
  double L = 0;
  for (int c = 0; c < 2; ++c) L += count[c] * std::log(count[c] / n);
  const Eigen::LDLT<MatrixXd> ldlt(S);
  return L - n / 2 * ldlt.vectorD().array().log().sum();
}

}  // namespace

TypeReading readTypesFromStitches(StitchGrid& g, const cv::Mat& aligned, const std::vector<cv::Mat>& typeMaps,
                                  const std::vector<cv::Mat>& gridMaps, const std::vector<cv::Rect>& templates,
                                  const std::vector<int>& templateTypes, double window, const TypeReadingOptions& o) {
  TypeReading out;
  const int n = int(g.centers.size());
  if (typeMaps.size() != 2 || gridMaps.size() != 2) return out.reason = "only two stitch types are read again", out;
  // Fewer cells than this leave too few per class for the discriminant's covariance.
  if (n < 16) return out.reason = "fewer than 16 cells", out;
  if (g.extent.w <= 0 || g.extent.h <= 0) return out.reason = "no stitch extent", out;

  const std::vector<cv::Rect> windows = readWindows(g, typeMaps[0].size(), window);
  const std::vector<double> za = standardMargin(windows, typeMaps);
  if (za.empty()) return out.reason = "the types' maps do not differ over the cells", out;
  // The grid's maps are the types' own where the grid is placed on them (one template per type).
  const bool shared = gridMaps[0].data == typeMaps[0].data && gridMaps[1].data == typeMaps[1].data;
  const std::vector<double> zb = shared ? za : standardMargin(windows, gridMaps);
  const bool sameMaps = zb.empty() || zb == za;

  // Features: the patches' leading principal components, then the maps' margins.
  cv::Mat grey;
  cv::cvtColor(aligned, grey, cv::COLOR_BGR2GRAY);
  MatrixXd P = cellPatches(g, grey, o.patchSamples);
  P.rowwise() -= P.colwise().mean();
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(P.transpose() * P / n);
  const int k = std::max(1, std::min(o.components, n / 4));
  const MatrixXd pcs = P * eig.eigenvectors().rightCols(k);
  MatrixXd X(n, k + (sameMaps ? 1 : 2));
  X.leftCols(k) = pcs;
  for (int i = 0; i < n; ++i) {
    X(i, k) = za[size_t(i)];
    if (!sameMaps) X(i, k + 1) = zb[size_t(i)];
  }

  // The cell under each template keeps the template's type: the user said what it is.
  std::vector<std::pair<int, int>> fixedCells;
  for (size_t t = 0; t < templates.size(); ++t) {
    const cv::Point2f c(templates[t].x + 0.5f * (templates[t].width - 1), templates[t].y + 0.5f * (templates[t].height - 1));
    int best = -1;
    double bestD = 0.25;  // (half a stitch)^2, in stitch units
    for (int i = 0; i < n; ++i) {
      const double dx = (g.centers[size_t(i)].x - c.x) / g.extent.w, dy = (g.centers[size_t(i)].y - c.y) / g.extent.h;
      if (dx * dx + dy * dy < bestD) bestD = dx * dx + dy * dy, best = i;
    }
    if (best >= 0 && templateTypes[t] >= 0 && templateTypes[t] < 2) fixedCells.push_back({best, templateTypes[t]});
  }

  // Three starts: the types' maps, the grid's maps, and both (their standardised margins summed).
  struct Start {
    const char* name;
    Labels y;
  };
  std::vector<Start> starts;
  auto signOf = [&](auto margin) {
    Labels y(size_t(n), 0);
    for (int i = 0; i < n; ++i) y[size_t(i)] = margin(i) > 0;
    return y;
  };
  starts.push_back({"types' maps", signOf([&](int i) { return za[size_t(i)]; })});
  if (!sameMaps) {
    starts.push_back({"grid's maps", signOf([&](int i) { return zb[size_t(i)]; })});
    starts.push_back({"both maps", signOf([&](int i) { return za[size_t(i)] + zb[size_t(i)]; })});
  }
  double bestL = -std::numeric_limits<double>::infinity();
  std::optional<Labels> kept;
  VectorXd keptF;
  for (const Start& s : starts) {
    VectorXd f;
    const std::optional<Labels> y = classificationEm(X, s.y, o.maxIterations, f);
    if (!y) continue;
    bool holds = true;
    for (const auto& [cell, type] : fixedCells) holds = holds && (*y)[size_t(cell)] == type;
    if (!holds) continue;
    const double L = classificationLogLikelihood(X, *y);
    if (L > bestL) bestL = L, kept = y, keptF = f, out.start = s.name;
  }
  if (!kept) return out.reason = "no start kept both types and the templates' types", out;

  out.applied = true;
  out.logLikelihood = bestL;
  // The repeat's weight of a cell: how far it lies on its side of the discriminant, times how
  // typical it is of its class: the chance that a cell of that class lies farther out
  // (chi-square tail of its squared Mahalanobis distance, one degree of freedom per
  // feature). A cell that looks like neither type (an occluder, a flyaway across it) lies far
  // from both classes, and a linear discriminant alone would call it confident.
  MatrixXd S;
  VectorXd mean[2];
  int count[2];
  withinCovariance(X, *kept, 1, 1e-3, S, mean, count);
  const Eigen::LDLT<MatrixXd> ldlt(S);
  const double dof = double(X.cols());
  out.margins.resize(size_t(n));
  for (int i = 0; i < n; ++i) {
    const int y = (*kept)[size_t(i)];
    const VectorXd r = X.row(i).transpose() - mean[y];
    const double d2 = r.dot(ldlt.solve(r));
    out.changed += g.labels[size_t(i)] != y;
    g.labels[size_t(i)] = y;
    out.margins[size_t(i)] = float(std::abs(keptF[i]) * boost::math::gamma_q(dof / 2, d2 / 2));
  }
  return out;
}

}  // namespace knit
