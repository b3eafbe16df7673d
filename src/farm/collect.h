// knitfarm collect: an index of a farm's jobs (CSV and JSON: varied values, outputs, time,
// samples per second) and a contact sheet of its renders labelled by their varied values.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace knit::farm {

struct CollectResult {
  size_t jobs = 0, done = 0, tiles = 0;
  std::vector<std::string> warnings;  ///< e.g. no font for the labels
};

/// Writes FARMDIR/index.csv, FARMDIR/index.json and FARMDIR/contact_sheet.png (the first PNG
/// output of every job, `tileWidth` pixels wide, a grey tile where it is missing).
CollectResult collectFarm(const std::filesystem::path& farmDir, int tileWidth = 256);

}  // namespace knit::farm
