#include "stitch/pattern.h"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

namespace knit {

Pattern Pattern::tiled(int r, int c) const {
  Pattern p;
  p.rows = r;
  p.cols = c;
  p.repeatRows = std::min(repeatHeight(), r);
  p.repeatCols = std::min(repeatWidth(), c);
  p.inTheRound = inTheRound;
  p.cells.resize(size_t(r) * c);
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) p.at(i, j) = at(i % p.repeatRows, j % p.repeatCols);
  return p;
}

namespace {

/// The smallest column and row periods q with `holds(q, axis)` (axis 0: columns, 1: rows).
template <class Holds>
void smallestPeriods(Pattern& p, Holds holds) {
  int qc = 1, qr = 1;
  while (qc < p.cols && !holds(qc, 0)) ++qc;
  while (qr < p.rows && !holds(qr, 1)) ++qr;
  p.repeatCols = qc;
  p.repeatRows = qr;
}

}  // namespace

void Pattern::findSmallestTilingRepeat() {
  smallestPeriods(*this, [&](int q, int axis) {
    if ((axis == 0 ? cols : rows) % q != 0) return false;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        if (at(r, c) != (axis == 0 ? at(r, (c + q) % cols) : at((r + q) % rows, c))) return false;
    return true;
  });
}

void Pattern::findSmallestRepeatOfView() {
  smallestPeriods(*this, [&](int q, int axis) {
    for (int r = axis == 1 ? q : 0; r < rows; ++r)
      for (int c = axis == 0 ? q : 0; c < cols; ++c)
        if (at(r, c) != (axis == 0 ? at(r, c % q) : at(r % q, c))) return false;
    return true;
  });
}

std::vector<std::string> Pattern::chartRows() const {
  std::vector<std::string> out;
  for (int i = 0; i < rows; ++i) {
    std::string s;
    for (int j = 0; j < cols; ++j) s += at(i, j) == Stitch::Knit ? 'K' : 'P';
    out.push_back(s);
  }
  return out;
}

const std::vector<std::string>& patternNames() {
  static const std::vector<std::string> names = {"stockinette", "reverse_stockinette", "garter",
                                                 "rib1x1", "rib2x2", "seed", "moss", "basketweave", "checkerboard", "diamond"};
  return names;
}

Pattern namedPattern(const std::string& name) {
  // Repeats as the RS shows them, bottom row first.
  if (name == "stockinette") return patternFromChart({"K"});
  if (name == "reverse_stockinette") return patternFromChart({"P"});
  // Garter: every row knitted flat, so the RS alternates knit and purl rows.
  if (name == "garter") return patternFromChart({"K", "P"});
  if (name == "rib1x1") return patternFromChart({"KP"});
  if (name == "rib2x2") return patternFromChart({"KKPP"});
  if (name == "seed") return patternFromChart({"KP", "PK"});
  // Moss (US convention): the seed offset every second row.
  if (name == "moss") return patternFromChart({"KP", "KP", "PK", "PK"});
  if (name == "basketweave")
    return patternFromChart({"KKKKPPPP", "KKKKPPPP", "KKKKPPPP", "KKKKPPPP",
                             "PPPPKKKK", "PPPPKKKK", "PPPPKKKK", "PPPPKKKK"});
  // Checkerboard: 3x3 blocks of knit and purl.
  if (name == "checkerboard")
    return patternFromChart({"KKKPPP", "KKKPPP", "KKKPPP", "PPPKKK", "PPPKKK", "PPPKKK"});
  // Diamond: a purl diamond outline, |x - 4| + |y - 4| = 4, on a knit ground (9 x 9 repeat).
  if (name == "diamond") {
    std::vector<std::string> rows;
    for (int y = 0; y < 9; ++y) {
      std::string r;
      for (int x = 0; x < 9; ++x) r += std::abs(x - 4) + std::abs(y - 4) == 4 ? 'P' : 'K';
      rows.push_back(r);
    }
    return patternFromChart(rows);
  }
  throw std::invalid_argument("unknown pattern name '" + name + "'");
}

Pattern patternFromChart(const std::vector<std::string>& rowsBottomFirst) {
  if (rowsBottomFirst.empty()) throw std::invalid_argument("chart has no rows");
  Pattern p;
  p.rows = int(rowsBottomFirst.size());
  p.cols = int(rowsBottomFirst[0].size());
  if (p.cols == 0) throw std::invalid_argument("row 1: empty row");
  if (rowsBottomFirst.size() > size_t(kMaxPatternSide) || rowsBottomFirst[0].size() > size_t(kMaxPatternSide) ||
      double(rowsBottomFirst.size()) * double(rowsBottomFirst[0].size()) > double(kMaxPatternCells))
    throw std::invalid_argument(std::to_string(rowsBottomFirst[0].size()) + " sts x " + std::to_string(rowsBottomFirst.size()) +
                                " rows, expected at most " + std::to_string(kMaxPatternSide) + " of each and " +
                                std::to_string(kMaxPatternCells) + " stitches in all");
  for (int i = 0; i < p.rows; ++i) {
    const std::string& r = rowsBottomFirst[i];
    if (int(r.size()) != p.cols)
      throw std::invalid_argument("row " + std::to_string(i + 1) + ": " + std::to_string(r.size()) +
                                  " stitches, expected " + std::to_string(p.cols));
    for (int j = 0; j < p.cols; ++j) {
      char ch = r[j];
      if (ch == 'K' || ch == 'k') p.cells.push_back(Stitch::Knit);
      else if (ch == 'P' || ch == 'p') p.cells.push_back(Stitch::Purl);
      else
        throw std::invalid_argument("row " + std::to_string(i + 1) + ", column " + std::to_string(j + 1) +
                                    ": '" + std::string(1, ch) + "', expected K or P");
    }
  }
  return p;
}

}  // namespace knit
