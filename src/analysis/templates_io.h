// knitscan's template rectangles as the user gives them: "TYPE:X,Y,W,H" on the command line,
// or a JSON file {"templates": [{"type": "knit", "rect": [x, y, w, h]}, ...]}.
#pragma once

#include <string>
#include <vector>

#include "analysis/scan.h"

namespace knit {

/// One --templates value, TYPE:X,Y,W,H in photo pixels (x, y in [-1e9, 1e9], w, h in
/// [0, 1e9]). Throws knit::InputError naming --templates and the value.
TemplateSpec parseTemplateOption(const std::string& value);
/// The templates of a JSON text (`file` names it in errors). Throws knit::InputError with the
/// JSON pointer of the offending value.
std::vector<TemplateSpec> parseTemplatesJson(const std::string& text, const std::string& file);
/// The same for a file (a regular file of bounded size, core/text_file.h).
std::vector<TemplateSpec> loadTemplatesFile(const std::string& file);

}  // namespace knit
