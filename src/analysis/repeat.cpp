#include "analysis/repeat.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace knit {

namespace {

/// M_max^s for repeat size (r, c) and its distance D_s (Sec. 4.5), each cell voting with its
/// weight; `weighted` the weighted distance.
int majorityRepeat(const LabelGrid& m, const std::vector<double>& weight, int numTypes, int r, int c, std::vector<int>& repeat,
                   double& weighted) {
  std::vector<double> count(size_t(r) * c * numTypes, 0.0);
  std::vector<double> like(size_t(r) * c * numTypes, 0.0);
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j) {
      const size_t k = (size_t(i % r) * c + j % c) * numTypes + m.at(i, j);
      count[k] += weight[size_t(i) * m.cols + j];
      like[k] += m.scores.empty() ? 0.0 : m.scores[size_t(i) * m.cols + j];
    }
  repeat.assign(size_t(r) * c, 0);
  for (size_t p = 0; p < repeat.size(); ++p) {
    int best = 0;
    for (int t = 1; t < numTypes; ++t) {
      const size_t a = p * numTypes + t, b = p * numTypes + best;
      if (count[a] > count[b] || (count[a] == count[b] && like[a] > like[b])) best = t;
    }
    repeat[p] = best;
  }
  int d = 0;
  weighted = 0;
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j)
      if (m.at(i, j) != repeat[size_t(i % r) * c + j % c]) ++d, weighted += weight[size_t(i) * m.cols + j];
  return d;
}

/// Each cell's weight: min(1, margin / median margin); 1 everywhere without margins or where
/// the median is 0.
std::vector<double> cellWeights(const LabelGrid& m) {
  const size_t n = size_t(m.rows) * m.cols;
  std::vector<double> w(n, 1.0);
  if (m.margins.size() != n) return w;
  std::vector<float> sorted = m.margins;
  std::nth_element(sorted.begin(), sorted.begin() + long(n / 2), sorted.end());
  const double median = sorted[n / 2];
  if (!(median > 0)) return w;
  for (size_t k = 0; k < n; ++k) w[k] = std::min(1.0, std::max(0.0, double(m.margins[k])) / median);
  return w;
}

}  // namespace

void chooseRepeatStart(RepeatResult& res) {
  const int r = res.rows, c = res.cols;
  bool haveSymmetric = false;
  int bestChanges = -1;
  for (int dr = 0; dr < r; ++dr)
    for (int dc = 0; dc < c; ++dc) {
      std::vector<int> s(size_t(r) * c);
      for (int i = 0; i < r; ++i)
        for (int j = 0; j < c; ++j) s[size_t(i) * c + j] = res.repeat[size_t((i + dr) % r) * c + (j + dc) % c];
      // Law of Symmetry: every row reads the same from both sides.
      bool sym = true;
      for (int i = 0; i < r && sym; ++i)
        for (int j = 0; j < c / 2 && sym; ++j) sym = s[size_t(i) * c + j] == s[size_t(i) * c + c - 1 - j];
      // Law of Pragnanz: type changes between adjacent rows and adjacent columns.
      int changes = 0;
      for (int i = 0; i < r; ++i)
        for (int j = 0; j < c; ++j) {
          if (i + 1 < r) changes += s[size_t(i) * c + j] != s[size_t(i + 1) * c + j];
          if (j + 1 < c) changes += s[size_t(i) * c + j] != s[size_t(i) * c + j + 1];
        }
      const bool better = bestChanges < 0 || (sym && !haveSymmetric) || (sym == haveSymmetric && changes < bestChanges);
      if (better) {
        haveSymmetric = sym;
        bestChanges = changes;
        res.startRow = dr, res.startCol = dc;
        res.symmetric = sym;
        res.typeChanges = changes;
        res.startedRepeat = s;
      }
    }
}

RepeatResult detectRepeat(const LabelGrid& m, int numTypes) {
  if (m.rows * m.cols < 2 || int(m.labels.size()) != m.rows * m.cols)
    throw std::invalid_argument("repeat detection needs a grid of at least two stitches");
  RepeatResult best;
  bool have = false;
  std::vector<int> rep;
  // A larger repeat (a multiple of the true one above all) always matches D_s or beats it by
  // absorbing errors into sparsely voted positions, so sizes are ranked by description length:
  // log2(R C) bits to name each corrected cell plus log2(types) bits per repeat cell.
  const double cellBits = std::log2(double(m.rows) * m.cols), typeBits = std::log2(double(std::max(2, numTypes)));
  const std::vector<double> weight = cellWeights(m);
  double bestCost = 0;
  for (int r = 1; r <= m.rows; ++r)
    for (int c = 1; c <= m.cols; ++c) {
      if (!(2 * r <= m.rows || 2 * c <= m.cols)) continue;
      double weighted = 0;
      const int d = majorityRepeat(m, weight, numTypes, r, c, rep, weighted);
      const double cost = weighted * cellBits + r * c * typeBits;
      const bool better = !have || cost < bestCost - 1e-9 ||
                          (std::abs(cost - bestCost) <= 1e-9 && r + c < best.rows + best.cols);
      if (better) {
        have = true;
        bestCost = cost;
        best.rows = r, best.cols = c, best.distance = d, best.repeat = rep;
      }
    }
  if (!have) throw std::invalid_argument("the grid holds fewer than two repeats of any size");
  // Correct every tile to M_max^s.
  best.corrected = m;
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j) {
      const int want = best.repeat[size_t(i % best.rows) * best.cols + j % best.cols];
      if (m.at(i, j) != want) {
        best.corrected.labels[size_t(i) * m.cols + j] = want;
        best.correctedCells.push_back(i * m.cols + j);
      }
    }
  chooseRepeatStart(best);
  return best;
}

}  // namespace knit
