// knitscan's templates (analysis/templates_io.h): the first byte picks the --templates value
// or the JSON file, the rest is the text; templates or knit::InputError out.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "analysis/templates_io.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    if (data[0] & 1) {
      const knit::TemplateSpec t = knit::parseTemplateOption(text);
      if (t.rect.width < 0 || t.rect.height < 0) std::abort();
    } else {
      for (const auto& t : knit::parseTemplatesJson(text, "fuzz.json"))
        if (t.rect.width < 0 || t.rect.height < 0 || t.type.empty()) std::abort();
    }
  } catch (const knit::InputError&) {
  }
  return 0;
}
