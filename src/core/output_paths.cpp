#include "core/output_paths.h"

#include <algorithm>
#include <cctype>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstring>

#include "core/atomic_file.h"
#include "core/error.h"

namespace fs = std::filesystem;

namespace knit {
namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

fs::path canonicalOrAbsolute(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(p, ec);
  if (ec) c = fs::absolute(p, ec).lexically_normal();
  return c;
}
}  // namespace

bool sameFile(const fs::path& a, const fs::path& b) {
  if (a.empty() || b.empty()) return false;
  std::error_code ea, eb;
  if (fs::exists(a, ea) && fs::exists(b, eb)) {
    std::error_code ec;
    const bool same = fs::equivalent(a, b, ec);
    if (!ec) return same;
  }
  return canonicalOrAbsolute(a) == canonicalOrAbsolute(b);
}

void checkOutputs(const std::vector<RolePath>& inputs, const std::vector<RolePath>& outputs) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    const RolePath& out = outputs[i];
    if (out.path.empty()) continue;
    for (const RolePath& in : inputs)
      if (sameFile(out.path, in.path))
        throw InputError(out.path.string(), out.role, "is " + in.role + "; refusing to overwrite an input");
    for (size_t j = 0; j < i; ++j)
      if (sameFile(out.path, outputs[j].path))
        throw InputError(out.path.string(), out.role, "is also the " + outputs[j].role + " output; each output needs its own path");
  }
}

namespace {

[[noreturn]] void refuse(const RolePath& out, const std::string& what) { throw InputError(out.path.string(), out.role, what); }

/// The folder an output goes into; refused when it cannot hold a new file of that name.
fs::path checkedParent(const RolePath& out, bool createParents) {
  const std::string name = out.path.filename().string();
  if (name.empty() || name == "." || name == "..") refuse(out, "expected a path that ends in a file or folder name");
  const fs::path dir = out.path.parent_path().empty() ? fs::path(".") : out.path.parent_path();
  long nameMax = ::pathconf(dir.c_str(), _PC_NAME_MAX);
  if (nameMax <= 0) nameMax = 255;
  if (name.size() > size_t(nameMax))
    refuse(out, "expected a file name of at most " + std::to_string(nameMax) + " bytes, got " + std::to_string(name.size()));
  std::error_code ec;
  if (fs::absolute(out.path, ec).string().size() >= PATH_MAX)
    refuse(out, "expected a path of at most " + std::to_string(PATH_MAX - 1) + " bytes");
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0) {
    const int err = errno;
    if (err == ENOENT && createParents) {
      // Created later (AtomicDir): the nearest existing folder above must take a new folder.
      fs::path up = dir;
      while (!up.empty() && ::stat(up.c_str(), &st) != 0 && errno == ENOENT) up = up.has_parent_path() && up.parent_path() != up ? up.parent_path() : fs::path();
      if (up.empty()) up = ".";
      if (::stat(up.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
        refuse(out, "expected a folder to write into, cannot create '" + dir.string() + "' below '" + up.string() + "'");
      const fs::path probe = up / (".knit-probe.tmp" + std::to_string(::getpid()));
      if (::mkdir(probe.c_str(), 0755) != 0 && errno != EEXIST)
        refuse(out, "expected a writable folder, cannot create '" + dir.string() + "' (" + std::strerror(errno) + ")");
      ::rmdir(probe.c_str());
      return fs::path();  // to be created: nothing more to probe
    }
    if (err == ENOENT) refuse(out, "expected an existing folder, '" + dir.string() + "' does not exist");
    refuse(out, "expected a folder to write into, cannot reach '" + dir.string() + "' (" + std::strerror(err) + ")");
  }
  if (!S_ISDIR(st.st_mode)) refuse(out, "expected a folder to write into, '" + dir.string() + "' is not a folder");
  return dir;
}

/// What is at the output path now: refused when it loops through symbolic links.
bool existingKind(const RolePath& out, struct stat& st) {
  struct stat l;
  if (::lstat(out.path.c_str(), &l) != 0) return false;
  if (::stat(out.path.c_str(), &st) != 0) {
    if (errno == ELOOP) refuse(out, "expected a file or a link to one, got a symbolic link that loops");
    st = l;  // a dangling link: replaced by the output
  }
  return true;
}

/// Creates and removes `probe` (the temporary the writer will use): the folder takes new files.
void probeCreate(const RolePath& out, const fs::path& probe, const fs::path& dir, bool folder) {
  const int fd = folder ? (::mkdir(probe.c_str(), 0755) == 0 ? 0 : -1) : ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW, 0644);
  if (fd < 0 && errno != EEXIST)
    refuse(out, "expected a writable folder, cannot create a " + std::string(folder ? "folder" : "file") + " in '" + dir.string() +
                    "' (" + std::strerror(errno) + ")");
  if (fd < 0) return;  // a temporary of this process exists already: the folder takes files
  if (!folder) ::close(fd);
  if (folder) ::rmdir(probe.c_str());
  else ::unlink(probe.c_str());
}

}  // namespace

void checkOutputWritable(const RolePath& output) {
  if (output.path.empty()) return;
  const fs::path dir = checkedParent(output, false);
  struct stat st;
  if (existingKind(output, st) && S_ISDIR(st.st_mode)) refuse(output, "expected a file path, got a folder");
  probeCreate(output, AtomicFile::temporaryFor(output.path), dir, false);
}

void checkOutputFolderWritable(const RolePath& output, bool createParents) {
  if (output.path.empty()) return;
  const fs::path dir = checkedParent(output, createParents);
  if (dir.empty()) return;  // its folder is yet to be created, and can be
  struct stat st;
  if (existingKind(output, st) && !S_ISDIR(st.st_mode)) refuse(output, "expected an output folder, got a file");
  probeCreate(output, AtomicFile::temporaryFor(output.path), dir, true);
}

void checkOutputFolderFillable(const RolePath& output) {
  if (output.path.empty()) return;
  struct stat st;
  if (::stat(output.path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    probeCreate(output, output.path / (".knit-probe.tmp" + std::to_string(::getpid())), output.path, false);
    return;
  }
  checkOutputFolderWritable(output, true);
}

void checkOutputExtension(const RolePath& output, std::initializer_list<const char*> extensions) {
  if (output.path.empty()) return;
  const std::string ext = lower(output.path.extension().string());
  std::string list;
  for (const char* e : extensions) {
    if (ext == e) return;
    list += (list.empty() ? "" : " or ") + std::string(e);
  }
  throw InputError(output.path.string(), output.role, "expected a path ending in " + list);
}

}  // namespace knit
