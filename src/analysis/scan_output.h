// What knitscan writes (issue: knitscan outputs): the pattern in every form src/stitch defines
// (pattern JSON that knitrender reads, chart SVG and PNG with the repeat boxed, written
// instructions, knitout), the grid drawn over the aligned photo, the likelihood maps as
// images, and a report JSON. Every file is written atomically.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "analysis/scan.h"
#include "stitch/pattern.h"

namespace knit {

/// The recovered pattern for knitting: the started repeat (Sec. 4.6) tiled to the grid's size,
/// the repeat recorded. Requires every type to be "knit" or "purl"; throws
/// std::invalid_argument otherwise.
Pattern scannedPattern(const ScanResult& r);

/// A chart image (one square a stitch, knit blank and purl a dot as the RS shows them, row
/// numbers where each row starts, the repeat boxed in red, a key), CV_8UC3.
cv::Mat chartImage(const Pattern& p);

/// Writes into `dir` (created if needed): report.json always; likelihood_<type>.png and
/// likelihood_max.png when the maps exist and (on failure) `debug` is set; grid_overlay.png when
/// a grid exists; pattern.json, chart.svg, chart.png, instructions.txt and pattern.k on success
/// when the types are knit and purl.
void writeScanOutputs(const std::filesystem::path& dir, const std::string& photoName, const ScanResult& r,
                      const ScanOptions& o, bool debug);

/// Every file writeScanOutputs may write into `dir` for templates of these stitch types.
std::vector<std::filesystem::path> scanOutputFiles(const std::filesystem::path& dir, const std::vector<std::string>& types);

}  // namespace knit
