// FNV-1a, 64 bit: the hash of scene files' canonical JSON, capture specs and over-long names.
#pragma once

#include <cstdint>
#include <string_view>

namespace knit {

constexpr uint64_t kFnv1aOffset = 1469598103934665603ull;

/// FNV-1a of `s`, continuing from `h` (the offset basis by default).
inline uint64_t fnv1a(std::string_view s, uint64_t h = kFnv1aOffset) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

}  // namespace knit
