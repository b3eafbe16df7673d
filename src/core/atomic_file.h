// Outputs are written to a temporary file beside the target and renamed at the end, so an
// interrupted or failed run never leaves half a file.
//
// Temporaries are named `.STEM.tmpPID.EXT` beside their target (a stem too long for the file
// system's 255-byte names is shortened and given a hash of the whole name). An interrupt
// (SIGINT, SIGTERM) removes them; a SIGKILL cannot, so each AtomicFile (and AtomicDir) also
// removes, when it is created, the stale temporaries of its own target: those whose PID is not
// a live process on this host (kill(pid, 0) fails with ESRCH) and that were last modified more
// than kStaleTemporarySeconds ago. On a file system shared between hosts a PID from another
// host can look dead here; the age keeps a temporary that another host is writing right now,
// but a run elsewhere that stays longer than that on one temporary (a Mitsuba export folder
// during its render) can lose it to a run here with the same target.
#pragma once

#include <filesystem>
#include <string>
#include <utility>

namespace knit {

/// How old (by modification time) a temporary of a dead process must be before it is removed.
constexpr double kStaleTemporarySeconds = 60;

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
  /// Runs write(tempPath()); an exception from it comes back as std::runtime_error that names
  /// the target (the user's path) instead of the temporary: "out.exr: cannot write: ...".
  template <class F>
  void write(F&& write) {
    try {
      std::forward<F>(write)(temp_);
    } catch (const std::exception& e) {
      throwWriteError(e.what());
    }
  }
  /// Renames the temporary file onto the target.
  void commit();

  /// The temporary this process uses for `target`.
  static std::filesystem::path temporaryFor(const std::filesystem::path& target);
  /// Removes the stale temporaries of `target` (see the file comment): regular files, or
  /// directories with what they hold when `directories`. A caller that holds `target`
  /// exclusively (knitfarm's runner, under the job's lock) passes `heldExclusively`: then
  /// every other process's temporary of it is stale, whatever its age or host. Returns how
  /// many were removed.
  static int removeStaleTemporaries(const std::filesystem::path& target, bool directories = false,
                                    bool heldExclusively = false);

  /// Removes every uncommitted temporary file (and AtomicDir folder) of this process (safe in
  /// a signal handler's aftermath: called from the main thread when an interrupt was seen).
  static void removeAllPending();

 private:
  [[noreturn]] void throwWriteError(const std::string& what) const;
  std::filesystem::path target_, temp_;
  bool committed_ = false;
};

/// A temporary folder beside `target` (named as AtomicFile names its temporaries), created at
/// once (with the target's missing parents), that becomes `target` on commit(): renamed onto it
/// when `target` does not exist, else each file in it is renamed into `target` (replacing a
/// file of the same name). If never committed, it is removed with everything in it when this
/// object dies, and by AtomicFile::removeAllPending().
class AtomicDir {
 public:
  explicit AtomicDir(std::filesystem::path target);
  ~AtomicDir();
  AtomicDir(const AtomicDir&) = delete;
  AtomicDir& operator=(const AtomicDir&) = delete;

  const std::filesystem::path& tempPath() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  void commit();

 private:
  std::filesystem::path target_, temp_;
  bool committed_ = false;
};

/// Writes `text` to `file` through an AtomicFile; throws std::runtime_error naming the file
/// when the write fails.
void writeFileAtomically(const std::filesystem::path& file, const std::string& text);

}  // namespace knit
