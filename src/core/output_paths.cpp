#include "core/output_paths.h"

#include <algorithm>
#include <cctype>
#include <system_error>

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
