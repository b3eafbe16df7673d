#include "analysis/templates_io.h"

#include <nlohmann/json.hpp>

#include <charconv>
#include <algorithm>
#include <cctype>

#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"

namespace knit {
namespace {

// Template rectangles in photo pixels: coordinates and sizes up to a billion pixels, so that
// x + w (and what the scan computes from them) stays inside an int.
constexpr long long kMaxTemplateCoordinate = 1000000000;
const char* const kRectNames[4] = {"x", "y", "w", "h"};

/// The range of rectangle value k (x, y, w, h): sizes are not negative.
std::string rectRange(int k) { return k < 2 ? "[-1000000000, 1000000000]" : "[0, 1000000000]"; }
bool inRectRange(int k, long long v) { return v >= (k < 2 ? -kMaxTemplateCoordinate : 0) && v <= kMaxTemplateCoordinate; }

}  // namespace

TemplateSpec parseTemplateOption(const std::string& s) {
  // TYPE (letters and '_') ':' four comma-separated decimal integers, x and y with an optional
  // '-'; read by hand, as std::regex recurses per character and overflows the stack on long text.
  const size_t colon = s.find(':');
  auto isName = [](char c) { return std::isalpha((unsigned char)c) || c == '_'; };
  if (colon == 0 || colon == std::string::npos || !std::all_of(s.begin(), s.begin() + std::ptrdiff_t(colon), isName))
    throw InputError("--templates", s, "TYPE:X,Y,W,H (e.g. knit:120,80,40,40)");
  int v[4];
  size_t pos = colon + 1;
  for (int k = 0; k < 4; ++k) {
    const size_t end = k < 3 ? s.find(',', pos) : s.size();
    if (end == std::string::npos) throw InputError("--templates", s, "TYPE:X,Y,W,H (e.g. knit:120,80,40,40)");
    const std::string digits = s.substr(pos, end - pos);
    const bool sign = k < 2 && !digits.empty() && digits[0] == '-';
    if (digits.size() == size_t(sign) || digits.find_first_not_of("0123456789", sign) != std::string::npos)
      throw InputError("--templates", s, "TYPE:X,Y,W,H (e.g. knit:120,80,40,40)");
    long long x = 0;
    const auto [last, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), x);
    if (ec != std::errc() || last != digits.data() + digits.size() || !inRectRange(k, x))
      throw InputError("--templates", s, std::string("expected ") + kRectNames[k] + " in " + rectRange(k) + " photo pixels, got " + digits);
    v[k] = int(x);
    pos = end + 1;
  }
  return {s.substr(0, colon), cv::Rect(v[0], v[1], v[2], v[3])};
}

std::vector<TemplateSpec> parseTemplatesJson(const std::string& text, const std::string& file) {
  const nlohmann::json j = parseJson(text, file);
  if (!j.is_object() || !j.contains("templates") || !j["templates"].is_array())
    throw InputError(file, "/templates", "an array of {\"type\": name, \"rect\": [x, y, w, h]}");
  std::vector<TemplateSpec> out;
  for (size_t i = 0; i < j["templates"].size(); ++i) {
    const auto& t = j["templates"][i];
    const std::string where = "/templates/" + std::to_string(i);
    if (!t.is_object() || !t.contains("type") || !t["type"].is_string())
      throw InputError(file, where + "/type", "a stitch type name such as \"knit\"");
    if (!t.contains("rect") || !t["rect"].is_array() || t["rect"].size() != 4)
      throw InputError(file, where + "/rect", "[x, y, w, h] in photo pixels");
    for (const auto& v : t["rect"])
      if (!v.is_number_integer()) throw InputError(file, where + "/rect", "[x, y, w, h] as integers");
    const auto& r = t["rect"];
    int v[4];
    for (int k = 0; k < 4; ++k) {
      // An unsigned value above the range of long long is out of range too.
      const bool fits = !r[k].is_number_unsigned() || r[k].get<unsigned long long>() <= (unsigned long long)kMaxTemplateCoordinate;
      const long long x = fits ? r[k].get<long long>() : kMaxTemplateCoordinate + 1;
      if (!inRectRange(k, x))
        throw InputError(file, where + "/rect/" + std::to_string(k),
                         std::string("expected ") + kRectNames[k] + " in " + rectRange(k) + " photo pixels, got " + r[k].dump());
      v[k] = int(x);
    }
    out.push_back({t["type"].get<std::string>(), cv::Rect(v[0], v[1], v[2], v[3])});
  }
  return out;
}


std::vector<TemplateSpec> loadTemplatesFile(const std::string& file) {
  return parseTemplatesJson(readTextFile(file, "templates file"), file);
}

}  // namespace knit
