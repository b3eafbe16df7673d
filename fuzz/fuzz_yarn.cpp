// Yarn parameter files (yarn/yarn_io.h): JSON text in, parameters or knit::InputError out;
// what parses is written and read back unchanged.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/json_object.h"
#include "yarn/yarn_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string written;
  try {
    const nlohmann::json j = knit::parseJson(text, "fuzz.json");
    knit::YarnParams p;
    {
      knit::JsonObject o(j, "", "fuzz.json");
      p = knit::readYarnParams(o, nullptr);
    }
    written = knit::yarnParamsJson(p);
  } catch (const knit::InputError&) {
    return 0;
  }
  // The file this project writes must read back to the same file.
  try {
    const nlohmann::json j = knit::parseJson(written, "written.json");
    knit::JsonObject o(j, "", "written.json");
    if (knit::yarnParamsJson(knit::readYarnParams(o, nullptr)) != written) std::abort();
  } catch (const knit::InputError&) {
    std::abort();
  }
  return 0;
}
