// The text forms of a knit-purl pattern, shared by the forward path (knitrender reads them)
// and the inverse path (knitscan writes them):
//  - pattern JSON: {"chart": [rows, bottom row first], "repeat": [cols, rows], "construction": "flat"|"round"}
//  - chart text: one row a line, top row first as charts are drawn, "|" knit and "-" purl as
//    the RS shows them (K/P and "."/"o" read too), row numbers on the side where the row starts
//  - written instructions: "Row 1 (RS): *k2, p2; rep from * to end." (flat: WS rows are worked
//    from the other side, right and left and k and p swapped) or "Rnd 1: ..." in the round
//  - a chart image (SVG): one square a stitch, row numbers where rows start, the repeat boxed,
//    a key
//  - knitout (";!knitout-2") for a flat swatch on a two-bed machine, purls knitted on the back
//    bed after a transfer.
// Parsers throw knit::InputError naming the file, the line and column (or JSON pointer) and
// what was expected.
#pragma once

#include <filesystem>
#include <string>

#include "stitch/pattern.h"

namespace knit {

std::string patternJson(const Pattern& p);
Pattern patternFromJson(const std::string& text, const std::string& file);

std::string chartText(const Pattern& p);
Pattern patternFromChartText(const std::string& text, const std::string& file);

std::string writtenInstructions(const Pattern& p);
Pattern patternFromInstructions(const std::string& text, const std::string& file);

std::string chartSvg(const Pattern& p, const std::string& title = "");

/// Knitout for a flat swatch: cast on by alternating tucks, then per row the transfers of the
/// purl stitches to the back bed, one knit per stitch (front bed for knit, back for purl) in
/// alternating directions, the transfers back; carrier `carrier`.
std::string knitout(const Pattern& p, int carrier = 3);

/// Reads a pattern file by its content: JSON (starts with '{'), written instructions (starts
/// with "Cast on"), otherwise chart text.
Pattern loadPattern(const std::filesystem::path& file);

/// Writes the form its extension names: .json, .txt (chart text), .instructions.txt, .svg,
/// .k (knitout). Atomic.
void savePattern(const std::filesystem::path& file, const Pattern& p, const std::string& title = "");

}  // namespace knit
