// Error correction, repeat size and repeat position of a recovered stitch-type matrix
// (Trunz et al. 2019, Sec. 4.5-4.6).
#pragma once

#include <cstddef>
#include <vector>

namespace knit {

/// A matrix of stitch types (indices into the templates), row 0 the bottom row, row-major;
/// `scores` the likelihood each type was read with (for breaking ties), same layout;
/// `margins` how clearly each was read (typeMargins; empty: every cell as clearly).
struct LabelGrid {
  int rows = 0, cols = 0;
  std::vector<int> labels;
  std::vector<float> scores;
  std::vector<float> margins;
  int at(int r, int c) const { return labels[std::size_t(r) * cols + c]; }
};

struct RepeatResult {
  int rows = 0, cols = 0;    ///< repeat size s = (r, c)
  int distance = 0;          ///< D_s: the summed Hamming distance of the tiles to M_max^s (unweighted)
  std::vector<int> repeat;   ///< M_max^s, r x c, anchored at the grid's bottom left
  LabelGrid corrected;       ///< M with every tile replaced by M_max^s
  std::vector<int> correctedCells;  ///< indices (row * cols + col) of the cells changed
  // Sec. 4.6: where the repeat starts.
  int startRow = 0, startCol = 0;
  bool symmetric = false;    ///< the started repeat is mirror-symmetric along x
  int typeChanges = 0;       ///< stitch-type changes between adjacent rows and columns in it
  std::vector<int> startedRepeat;  ///< the repeat beginning at (startRow, startCol), r x c
};

/// Sec. 4.5: every repeat size with at least two repeats in one direction (2r <= R or
/// 2c <= C), the grid partitioned into tiles from the bottom left (the last ones unfinished),
/// a majority vote per tile position (ties to the type with the larger summed likelihood), the
/// sizes ranked by D_s log2(R C) + r c log2(types) (D_s alone, as the paper ranks, lets a
/// multiple of the repeat win by absorbing errors), then by the smallest r + c. With margins,
/// each cell votes and counts in D_s with the weight min(1, margin / median margin) (beyond
/// the paper): a cell read as clearly as the typical one weighs 1, a near-tie next to nothing,
/// so a repeat is not chosen for absorbing the readings that were guesses. The median is the
/// scale of a right reading because Sec. 4.5 assumes most cells are read right. Sec. 4.6: of the r x c cyclic starts, those
/// whose repeat is symmetric along x if any, and among them the one with the fewest type
/// changes (Law of Pragnanz); further ties to the lowest start. Needs a grid of at least 2 x 1.
RepeatResult detectRepeat(const LabelGrid& m, int numTypes);

/// The started repeat of a size (Sec. 4.6) for a given r x c repeat: fills startRow, startCol,
/// symmetric, typeChanges and startedRepeat.
void chooseRepeatStart(RepeatResult& r);

}  // namespace knit
