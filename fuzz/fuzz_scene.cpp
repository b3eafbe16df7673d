// Scene files (scene/scene.h parseScene): JSON text in, a scene or knit::InputError out.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "scene/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // Relative yarn and pattern paths resolve beside a file that does not exist, so a scene
    // cannot make the harness read the corpus' own files.
    const knit::Scene s = knit::parseScene(text, "/nonexistent/fuzz/scene.json");
    (void)s;
  } catch (const knit::InputError&) {
  }
  return 0;
}
