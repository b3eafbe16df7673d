#include "atomic_file.h"

#include <unistd.h>

#include <fstream>
#include <mutex>
#include <stdexcept>
#include <set>

namespace knit {
namespace {
std::mutex& pendingMutex() {
  static std::mutex m;
  return m;
}
std::set<std::string>& pending() {
  static std::set<std::string> s;
  return s;
}
}  // namespace

AtomicFile::AtomicFile(std::filesystem::path target) : target_(std::move(target)) {
  auto dir = target_.parent_path();
  std::string name = "." + target_.stem().string() + ".tmp" + std::to_string(::getpid()) +
                     target_.extension().string();
  temp_ = dir / name;
  std::lock_guard<std::mutex> lock(pendingMutex());
  pending().insert(temp_.string());
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
  std::lock_guard<std::mutex> lock(pendingMutex());
  pending().erase(temp_.string());
}

void AtomicFile::commit() {
  std::filesystem::rename(temp_, target_);
  committed_ = true;
}

void AtomicFile::removeAllPending() {
  std::lock_guard<std::mutex> lock(pendingMutex());
  for (const auto& p : pending()) {
    std::error_code ec;
    std::filesystem::remove(p, ec);
  }
}

void writeFileAtomically(const std::filesystem::path& file, const std::string& text) {
  AtomicFile out(file);
  {
    std::ofstream os(out.tempPath(), std::ios::binary);
    os << text;
    if (!os) throw std::runtime_error(file.string() + ": write failed");
  }
  out.commit();
}

}  // namespace knit
