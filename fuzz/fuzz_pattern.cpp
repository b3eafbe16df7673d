// Patterns in every input form (stitch/pattern_io.h): the first byte picks JSON, chart text
// or written instructions, the rest is the text. What parses must survive the round trip
// through every form this project writes, and its SVG and knitout must be written.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "stitch/pattern_io.h"

namespace {
bool sameStitches(const knit::Pattern& a, const knit::Pattern& b) {
  return a.rows == b.rows && a.cols == b.cols && a.cells == b.cells;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  knit::Pattern p;
  try {
    switch (data[0] % 3) {
      case 0: p = knit::patternFromJson(text, "fuzz.json"); break;
      case 1: p = knit::patternFromChartText(text, "fuzz.txt"); break;
      default: p = knit::patternFromInstructions(text, "fuzz.instructions.txt"); break;
    }
  } catch (const knit::InputError&) {
    return 0;
  }
  // Large patterns are legal, but their text forms cost seconds; the round trips are checked
  // where they are quick.
  if (double(p.rows) * p.cols > 20000) return 0;
  try {
    if (!(knit::patternFromJson(knit::patternJson(p), "written.json") == p)) std::abort();
    if (!sameStitches(knit::patternFromChartText(knit::chartText(p), "written.txt"), p)) std::abort();
    if (!sameStitches(knit::patternFromInstructions(knit::writtenInstructions(p), "written.instructions.txt"), p)) std::abort();
  } catch (const knit::InputError&) {
    std::abort();
  }
  if (knit::chartSvg(p).empty() || knit::knitout(p).empty()) std::abort();
  return 0;
}
