#include "core/text_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/error.h"

namespace knit {
namespace {

const char* fileKind(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

std::string mib(uint64_t bytes) {
  char buf[32];
  if (bytes % (uint64_t(1) << 20) == 0) std::snprintf(buf, sizeof buf, "%llu MiB", (unsigned long long)(bytes >> 20));
  else std::snprintf(buf, sizeof buf, "%llu bytes", (unsigned long long)bytes);
  return buf;
}

}  // namespace

std::string readTextFile(const std::filesystem::path& file, const std::string& what, uint64_t maxBytes) {
  const std::string name = file.string();
  auto refuseKind = [&](mode_t m) {
    throw InputError(name, "", "expected the " + what + " to be a regular file, got " + fileKind(m));
  };
  auto refuseSize = [&](const std::string& got) {
    throw InputError(name, "", "expected a " + what + " of at most " + mib(maxBytes) +
                                   " (the limit of text inputs, checked before reading), got " + got);
  };
  // stat first: opening a FIFO would wait for a writer, reading a device would not end.
  struct stat st;
  if (::stat(name.c_str(), &st) != 0)
    throw InputError(name, "", "cannot open the " + what + " (" + std::strerror(errno) + ")");
  if (!S_ISREG(st.st_mode)) refuseKind(st.st_mode);
  if (uint64_t(st.st_size) > maxBytes) refuseSize(mib(uint64_t(st.st_size)));
  // O_NONBLOCK: should the path have become a FIFO since, open does not wait.
  const int fd = ::open(name.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw InputError(name, "", "cannot open the " + what + " (" + std::strerror(errno) + ")");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::fstat(fd, &st) != 0) throw InputError(name, "", "cannot read the " + what + " (" + std::strerror(errno) + ")");
  if (!S_ISREG(st.st_mode)) refuseKind(st.st_mode);
  if (uint64_t(st.st_size) > maxBytes) refuseSize(mib(uint64_t(st.st_size)));
  std::string text;
  text.reserve(size_t(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(name, "", "cannot read the " + what + " (" + std::strerror(errno) + ")");
    }
    if (n == 0) break;
    // A file that grows while it is read is held to the same limit.
    if (text.size() + size_t(n) > maxBytes) refuseSize("more (it grew while read)");
    text.append(buf, size_t(n));
  }
  return text;
}

std::string textPosition(const std::string& text, size_t offset) {
  offset = std::min(offset, text.size());
  size_t line = 1, lineStart = 0;
  for (size_t i = 0; i < offset; ++i)
    if (text[i] == '\n') ++line, lineStart = i + 1;
  return "line " + std::to_string(line) + ", column " + std::to_string(offset - lineStart + 1);
}

}  // namespace knit
