#include "atomic_file.h"

#include "core/hash.h"

#include <signal.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

namespace fs = std::filesystem;

namespace knit {
namespace {

std::mutex& pendingMutex() {
  static std::mutex m;
  return m;
}
/// Uncommitted temporaries of this process: path -> whether it is a folder.
std::map<std::string, bool>& pending() {
  static std::map<std::string, bool> s;
  return s;
}

constexpr size_t kMaxNameBytes = 255;  // NAME_MAX of Linux file systems
constexpr size_t kMaxPidDigits = 10;

/// "." + stem + ".tmp": what a temporary's name starts with, before the PID and the extension.
/// A stem that would make the name longer than kMaxNameBytes (with the longest PID) is cut
/// and followed by a hash of the whole target name, so the temporary can always be created
/// and two long names do not share one.
std::string temporaryPrefix(const fs::path& target) {
  const std::string stem = target.stem().string(), ext = target.extension().string();
  const size_t fixed = 1 + 4 + kMaxPidDigits + ext.size();
  if (fixed + stem.size() <= kMaxNameBytes) return "." + stem + ".tmp";
  const uint64_t h = fnv1a(target.filename().string());
  char hash[18];
  std::snprintf(hash, sizeof hash, "~%016llx", (unsigned long long)h);
  const size_t room = kMaxNameBytes > fixed + 17 ? kMaxNameBytes - fixed - 17 : 0;
  return "." + stem.substr(0, room) + hash + ".tmp";
}

double ageSeconds(const struct stat& st) {
  struct timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  return double(now.tv_sec - st.st_mtim.tv_sec) + 1e-9 * double(now.tv_nsec - st.st_mtim.tv_nsec);
}

/// Whether `pid` is not a process on this host: kill(pid, 0) fails with ESRCH. EPERM (a
/// process of another user) counts as alive.
bool deadHere(long long pid) {
  if (pid <= 0 || pid > 0x7fffffff) return false;
  return ::kill(pid_t(pid), 0) == -1 && errno == ESRCH;
}

/// Each target's folder is swept once per process.
bool firstSweep(const fs::path& target, bool directories) {
  static std::mutex m;
  static std::set<std::pair<std::string, bool>> swept;
  std::lock_guard<std::mutex> lock(m);
  std::error_code ec;
  const fs::path abs = fs::absolute(target, ec);
  return swept.insert({(ec ? target : abs).lexically_normal().string(), directories}).second;
}

void registerPending(const fs::path& p, bool dir) {
  std::lock_guard<std::mutex> lock(pendingMutex());
  pending()[p.string()] = dir;
}
void unregisterPending(const fs::path& p) {
  std::lock_guard<std::mutex> lock(pendingMutex());
  pending().erase(p.string());
}

}  // namespace

fs::path AtomicFile::temporaryFor(const fs::path& target) {
  return target.parent_path() / (temporaryPrefix(target) + std::to_string(::getpid()) + target.extension().string());
}

int AtomicFile::removeStaleTemporaries(const fs::path& target, bool directories, bool heldExclusively) {
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  const std::string prefix = temporaryPrefix(target), ext = target.extension().string();
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  int removed = 0;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() + ext.size() || name.compare(0, prefix.size(), prefix) != 0 ||
        name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
      continue;
    const std::string pid = name.substr(prefix.size(), name.size() - prefix.size() - ext.size());
    if (pid.empty() || pid.size() > kMaxPidDigits || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (std::stoll(pid) == ::getpid() || (!heldExclusively && !deadHere(std::stoll(pid)))) continue;
    struct stat st;
    if (::lstat(it->path().c_str(), &st) != 0) continue;
    if (!heldExclusively && ageSeconds(st) < kStaleTemporarySeconds) continue;
    std::error_code rc;
    if (S_ISREG(st.st_mode) && !directories) removed += fs::remove(it->path(), rc) ? 1 : 0;
    else if (S_ISDIR(st.st_mode) && directories) removed += fs::remove_all(it->path(), rc) > 0 ? 1 : 0;
  }
  return removed;
}

AtomicFile::AtomicFile(fs::path target) : target_(std::move(target)) {
  temp_ = temporaryFor(target_);
  if (firstSweep(target_, false)) removeStaleTemporaries(target_, false);
  registerPending(temp_, false);
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
  unregisterPending(temp_);
}

void AtomicFile::commit() {
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) throwWriteError("cannot rename its temporary onto it: " + ec.message());
  committed_ = true;
}

void AtomicFile::throwWriteError(const std::string& what) const {
  // Messages of the writers name the temporary; the user knows the target.
  std::string msg = what;
  for (const std::string& from : {temp_.string(), temp_.filename().string()}) {
    const std::string to = from == temp_.string() ? target_.string() : target_.filename().string();
    for (size_t at = msg.find(from); !from.empty() && at != std::string::npos; at = msg.find(from, at + to.size()))
      msg.replace(at, from.size(), to);
  }
  const std::string prefix = target_.string() + ": ";
  if (msg.compare(0, prefix.size(), prefix) == 0) msg = msg.substr(prefix.size());
  throw std::runtime_error(prefix + "cannot write: " + msg);
}

void AtomicFile::removeAllPending() {
  std::lock_guard<std::mutex> lock(pendingMutex());
  for (const auto& [p, dir] : pending()) {
    std::error_code ec;
    if (dir) fs::remove_all(p, ec);
    else fs::remove(p, ec);
  }
}

AtomicDir::AtomicDir(fs::path target) : target_(std::move(target)) {
  temp_ = AtomicFile::temporaryFor(target_);
  if (firstSweep(target_, true)) AtomicFile::removeStaleTemporaries(target_, true);
  std::error_code ec;
  if (!target_.parent_path().empty()) fs::create_directories(target_.parent_path(), ec);
  fs::remove_all(temp_, ec);
  registerPending(temp_, true);
  if (!fs::create_directory(temp_, ec) || ec) {
    unregisterPending(temp_);
    throw std::runtime_error(target_.string() + ": cannot create a temporary folder beside it: " + ec.message());
  }
}

AtomicDir::~AtomicDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(temp_, ec);
  }
  unregisterPending(temp_);
}

void AtomicDir::commit() {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(target_, ec))) {
    fs::rename(temp_, target_, ec);
    if (ec) throw std::runtime_error(target_.string() + ": cannot rename its temporary folder onto it: " + ec.message());
  } else {
    for (const auto& e : fs::directory_iterator(temp_)) {
      fs::rename(e.path(), target_ / e.path().filename(), ec);
      if (ec) throw std::runtime_error((target_ / e.path().filename()).string() + ": cannot move it into place: " + ec.message());
    }
    fs::remove_all(temp_, ec);
  }
  committed_ = true;
}

void writeFileAtomically(const fs::path& file, const std::string& text) {
  AtomicFile out(file);
  out.write([&](const fs::path& temp) {
    std::ofstream os(temp, std::ios::binary);
    os << text;
    os.close();
    if (!os) throw std::runtime_error(std::string("write failed: ") + std::strerror(errno));
  });
  out.commit();
}

}  // namespace knit
