// NumPy .npy output: version 1.0, little-endian float32, C order.
#pragma once

#include <cstddef>
#include <ostream>
#include <vector>

namespace knit {

/// Writes the header for `shape` and then shape's product of floats from `data`.
void writeNpyFloat32(std::ostream& os, const std::vector<size_t>& shape, const float* data);

}  // namespace knit
