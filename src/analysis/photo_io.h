// Reading a photo (knitscan, knitbench evaluate, knityarn infer): the header first, its
// pixels checked against the memory budget before anything is decoded, then the pixels,
// with every failure one line of ours (no library prints its own).
#pragma once

#include <opencv2/core.hpp>

#include <cstddef>
#include <string>

namespace knit {

/// The largest photo file read: 1 GiB.
constexpr uint64_t kMaxPhotoFileBytes = uint64_t(1) << 30;

/// The photo `file` as 8-bit BGR (grey replicated, alpha dropped, 16-bit scaled to 8, the
/// EXIF orientation applied), decoded by OpenImageIO. Before decoding, its header's size is
/// checked against the memory budget (core/budget.h): `bytesPerPixel` is what the caller will
/// spend per decoded pixel beside the decode itself, `use` says on what ("scanning"). Throws
/// knit::InputError naming the file: not a regular file or larger than kMaxPhotoFileBytes,
/// not an image, damaged, or over the budget.
cv::Mat readPhoto(const std::string& file, double bytesPerPixel = 0, const std::string& use = "decoding");

/// The same for a photo held in memory (`name` for errors): what the fuzz harness reads.
cv::Mat decodePhoto(const std::string& name, const void* data, size_t size, double bytesPerPixel = 0,
                    const std::string& use = "decoding");

}  // namespace knit
