// Outputs never destroy inputs: every tool checks its output paths against its input files,
// against each other and against the kind of file written there before it does any work.
#pragma once

#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

namespace knit {

/// A path with what it is to the command: for an input, a description ("the input scene",
/// "the scene's yarn file"); for an output, the option that names it ("--png", "-o").
struct RolePath {
  std::string role;
  std::filesystem::path path;
};

/// True when `a` and `b` name the same file: the same inode (std::filesystem::equivalent)
/// when both exist, the same path after std::filesystem::weakly_canonical otherwise.
bool sameFile(const std::filesystem::path& a, const std::filesystem::path& b);

/// Throws knit::InputError naming the output and its option when an output is the same file
/// as an input ("out.json: --png: is the input scene; refusing to overwrite an input") or as
/// an earlier output ("a.exr: --variance: is also the -o output; each output needs its own
/// path"). Empty paths are skipped.
void checkOutputs(const std::vector<RolePath>& inputs, const std::vector<RolePath>& outputs);

/// Throws knit::InputError unless `output`'s extension (compared without regard to case) is
/// one of `extensions` (each with its dot, e.g. ".png"): "out.exr: --png: expected a path
/// ending in .png". An empty path is skipped.
void checkOutputExtension(const RolePath& output, std::initializer_list<const char*> extensions);

/// Throws knit::InputError naming the output and its option ("/proc/x.exr: -o: expected a
/// writable folder, cannot create a file in '/proc' (No such file or directory)") when the file
/// cannot be written where it is to go: its folder is missing, not a folder, loops through
/// symbolic links or refuses a new file (found by creating and removing the temporary that
/// AtomicFile will write), the name is longer than the file system allows, or the path is an
/// existing folder or a symbolic link that loops. Checked before any work, so a long render
/// is never lost to a path it could not have written. An empty path is skipped.
void checkOutputWritable(const RolePath& output);

/// The same for an output folder (`--export-mitsuba DIR`, knitscan's `-o DIR`), written through
/// an AtomicDir: the folder may exist (as a folder) or not; the folder it goes into (created if
/// `createParents` and missing) must take the temporary folder beside it.
void checkOutputFolderWritable(const RolePath& output, bool createParents = false);

/// The same for an output folder that a tool fills file by file (knityarn sample, knitbench):
/// an existing one must take a new file, a missing one must be creatable.
void checkOutputFolderFillable(const RolePath& output);

}  // namespace knit
