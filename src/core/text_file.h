// Reading the tools' text inputs (scenes, yarn files, patterns, templates files): regular
// files only, with a size limit, so that /dev/zero, a FIFO or a directory is refused up front
// instead of read until memory runs out or waited on forever.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace knit {

/// The largest text input read: 64 MiB (the largest scene or pattern this project writes is
/// well under 1 MiB).
constexpr uint64_t kMaxTextFileBytes = uint64_t(64) << 20;

/// The whole content of a text input. `what` names it in errors ("scene file", "yarn file").
/// Throws knit::InputError naming the file when it cannot be opened, is not a regular file
/// (a directory, FIFO, socket or device), or is larger than maxBytes, before reading it.
std::string readTextFile(const std::filesystem::path& file, const std::string& what,
                         uint64_t maxBytes = kMaxTextFileBytes);

/// "line L, column C" (both from 1) of the byte at `offset` in `text`, for errors.
std::string textPosition(const std::string& text, size_t offset);

}  // namespace knit
