// Photos (analysis/photo_io.h decodePhoto): the bytes of a file in, an 8-bit BGR image of the
// header's size or knit::InputError out. The format is sniffed from the first bytes, so the
// fuzzer reaches every reader by their magic numbers (fuzz/dict/image.dict). The budget is
// lowered to 16 MiB (about 1.7 M pixels, so that each input decodes in well under a second)
// and a header claiming more is refused before anything is allocated.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "analysis/photo_io.h"
#include "core/budget.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  knit::setMemoryBudget(uint64_t(16) << 20);
  try {
    const cv::Mat img = knit::decodePhoto("fuzz", data, size);
    if (img.empty() || img.type() != CV_8UC3) std::abort();
  } catch (const knit::InputError&) {
  }
  return 0;
}
