#include "core/budget.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "core/error.h"

namespace knit {
namespace {
std::mutex budgetMutex;
uint64_t explicitBudget = 0;  // 0: not set
}  // namespace

bool parseByteSize(const std::string& text, uint64_t& bytes) {
  if (text.empty() || !(std::isdigit((unsigned char)text[0]) || text[0] == '.')) return false;
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !std::isfinite(x) || x <= 0) return false;
  std::string unit(end);
  while (!unit.empty() && unit.front() == ' ') unit.erase(unit.begin());
  for (auto& c : unit) c = char(std::tolower((unsigned char)c));
  double scale = 1;
  if (unit.empty() || unit == "b") scale = 1;
  else if (unit == "k" || unit == "kb" || unit == "kib") scale = 1024.0;
  else if (unit == "m" || unit == "mb" || unit == "mib") scale = 1024.0 * 1024;
  else if (unit == "g" || unit == "gb" || unit == "gib") scale = 1024.0 * 1024 * 1024;
  else if (unit == "t" || unit == "tb" || unit == "tib") scale = 1024.0 * 1024 * 1024 * 1024;
  else return false;
  const double b = x * scale;
  if (!(b >= double(1 << 20) && b <= std::ldexp(1.0, 50))) return false;
  bytes = uint64_t(b);
  return true;
}

std::string formatBytes(double bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int u = 0;
  while (bytes >= 1024 && u < 6) {
    bytes /= 1024;
    ++u;
  }
  char buf[48];
  std::snprintf(buf, sizeof buf, bytes < 10 && u > 0 ? "%.1f %s" : "%.0f %s", bytes, units[u]);
  return buf;
}

void setMemoryBudget(uint64_t bytes) {
  std::lock_guard<std::mutex> lock(budgetMutex);
  explicitBudget = bytes;
}

uint64_t memoryBudget() {
  {
    std::lock_guard<std::mutex> lock(budgetMutex);
    if (explicitBudget) return explicitBudget;
  }
  if (const char* env = std::getenv("KNIT_MAX_MEMORY"); env && *env) {
    uint64_t b = 0;
    if (!parseByteSize(env, b))
      throw InputError("KNIT_MAX_MEMORY", "", std::string("expected a size from 1M to 1024T such as 8G or 512M, got '") + env + "'");
    return b;
  }
  return kDefaultMemoryBudget;
}

std::string memoryBudgetSource() {
  {
    std::lock_guard<std::mutex> lock(budgetMutex);
    if (explicitBudget) return "--max-memory";
  }
  const char* env = std::getenv("KNIT_MAX_MEMORY");
  return env && *env ? "KNIT_MAX_MEMORY" : "default";
}

void checkMemory(const std::string& file, const std::string& where, double estimateBytes, const std::string& what) {
  const uint64_t budget = memoryBudget();
  if (estimateBytes <= double(budget)) return;
  const std::string source = memoryBudgetSource();
  throw InputError(file, where,
                   what + " needs about " + formatBytes(estimateBytes) + ", over the memory budget of " + formatBytes(double(budget)) +
                       (source == "default" ? "" : " (" + source + ")") + "; raise it with --max-memory or KNIT_MAX_MEMORY");
}

}  // namespace knit
