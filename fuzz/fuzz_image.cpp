// Photos (analysis/photo_io.h decodePhoto): the first byte picks the name's extension (which
// reader OpenImageIO tries first), the rest is the file. An 8-bit BGR image of the header's
// size or knit::InputError out; the budget is lowered so that a header claiming a huge image
// is refused before anything is allocated.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "analysis/photo_io.h"
#include "core/budget.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* const names[] = {"fuzz.png", "fuzz.jpg", "fuzz.tif", "fuzz.bmp", "fuzz.exr", "fuzz.ppm", "fuzz.webp", "fuzz"};
  knit::setMemoryBudget(uint64_t(256) << 20);
  try {
    const cv::Mat img = knit::decodePhoto(names[data[0] % 8], data + 1, size - 1);
    if (img.empty() || img.type() != CV_8UC3) std::abort();
  } catch (const knit::InputError&) {
  }
  return 0;
}
