// Outputs are written to a temporary file beside the target and renamed at the end, so an
// interrupted or failed run never leaves half a file.
#pragma once

#include <filesystem>
#include <string>

namespace knit {

/// A temporary path beside `target` that becomes `target` on commit(); if never committed,
/// the temporary file is removed when this object dies.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// The path to write to (same directory and extension as the target).
  const std::filesystem::path& tempPath() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  /// Renames the temporary file onto the target.
  void commit();

  /// Removes every uncommitted temporary file of this process (safe in a signal handler's
  /// aftermath: called from the main thread when an interrupt was seen).
  static void removeAllPending();

 private:
  std::filesystem::path target_, temp_;
  bool committed_ = false;
};

/// Writes `text` to `file` through an AtomicFile; throws std::runtime_error naming the file
/// when the write fails.
void writeFileAtomically(const std::filesystem::path& file, const std::string& text);

}  // namespace knit
