// Knit-purl patterns: a grid of stitch types as seen on the right side (RS) of the fabric.
// Row 0 is the bottom row (row 1 of a chart); column 0 is the leftmost column as the chart is
// drawn. Flat knitting reads RS rows right to left; the grid stores what the RS shows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace knit {

enum class Stitch : uint8_t { Knit, Purl };

/// The largest pattern any form is read in: at most this many stitches a row and rows ...
constexpr int kMaxPatternSide = 10000;
/// ... and at most this many stitches in all (4096 x 4096).
constexpr long long kMaxPatternCells = 1LL << 24;

struct Pattern {
  int rows = 0, cols = 0;
  std::vector<Stitch> cells;  ///< row-major, row 0 at the bottom
  int repeatRows = 0, repeatCols = 0;  ///< the repeat, anchored at the bottom left (0: the whole grid)
  bool inTheRound = false;             ///< worked in the round: every row from the RS, right to left

  Stitch at(int row, int col) const { return cells[size_t(row) * cols + col]; }
  Stitch& at(int row, int col) { return cells[size_t(row) * cols + col]; }
  int repeatHeight() const { return repeatRows > 0 ? repeatRows : rows; }
  int repeatWidth() const { return repeatCols > 0 ? repeatCols : cols; }
  bool operator==(const Pattern& o) const {
    return rows == o.rows && cols == o.cols && cells == o.cells && repeatHeight() == o.repeatHeight() &&
           repeatWidth() == o.repeatWidth() && inTheRound == o.inTheRound;
  }

  /// The pattern's repeat tiled to `rows` x `cols` stitches, anchored at the bottom left;
  /// the result records the repeat.
  Pattern tiled(int rows, int cols) const;
  /// The smallest repeat of a chart that is one repeat of a tiled fabric (a chart file, written
  /// instructions, a drawn benchmark chart): periods that divide the chart's size and hold
  /// cyclically, at(r, c) == at((r + q_r) mod rows, (c + q_c) mod cols). A 6 x 5 chart whose
  /// sixth column equals its first is still 6 wide: tiled, it repeats every 6 columns.
  void findSmallestTilingRepeat();
  /// The smallest repeat of a finite view of a fabric that is not tiled further (a cropped or
  /// scanned grid): the smallest periods with at(r, c) == at(r mod q_r, c mod q_c) over the
  /// view, whether they divide its size or not.
  void findSmallestRepeatOfView();
  /// One string per row, bottom row first, 'K' and 'P'.
  std::vector<std::string> chartRows() const;
};

/// Names accepted by namedPattern(), for error messages and docs.
const std::vector<std::string>& patternNames();

/// The repeat of a named pattern: stockinette, reverse_stockinette, garter, rib1x1, rib2x2,
/// seed, moss, basketweave, checkerboard, diamond. Throws std::invalid_argument for an
/// unknown name.
Pattern namedPattern(const std::string& name);

/// A pattern from chart rows of 'K'/'P' (case-insensitive), bottom row first. Throws
/// std::invalid_argument naming the row and column of a bad character or a ragged row, and for
/// a chart larger than kMaxPatternSide or kMaxPatternCells.
Pattern patternFromChart(const std::vector<std::string>& rowsBottomFirst);

}  // namespace knit
