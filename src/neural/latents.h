// Latent vectors for the Shapley analysis: an m x n matrix of floats (one latent vector per
// row), read from NumPy's .npy (float32 or float64, 2-D, C order) or from a float EXR whose
// rows are the vectors (first channel).
#pragma once

#include <cstddef>
#include <filesystem>
#include <vector>

namespace knit {

struct LatentMatrix {
  size_t rows = 0, cols = 0;
  std::vector<float> values;  ///< rows x cols, row-major
  const float* row(size_t r) const { return values.data() + r * cols; }
};

/// Throws knit::InputError naming the file and what was expected (dtype, rank, order, a
/// non-finite value with its row and column).
LatentMatrix readLatents(const std::filesystem::path& file);

/// Writes .npy version 1.0, little-endian float32 (for tests and tools).
void writeNpy(const std::filesystem::path& file, const LatentMatrix& m);

}  // namespace knit
