#include "farm/collect.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "farm/manifest.h"
#include "farm/state.h"
#include "farm/sweep.h"
#include "farm/image_meta.h"

namespace knit::farm {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {
// The font of the labels: DejaVu Sans from Debian's fonts-dejavu-core (scripts/setup.sh).
const char* kFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

std::string csvCell(std::string s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// "/objects/0/albedo" -> "albedo": the last part of a pointer names the key in a label.
std::string shortKey(const std::string& pointer) { return pointer.substr(pointer.rfind('/') + 1); }
}  // namespace

CollectResult collectFarm(const fs::path& farmDir, int tileWidth) {
  const std::vector<Job> jobs = readManifest(farmDir);
  const std::vector<JobView> views = viewJobs(farmDir, jobs, nullptr);
  CollectResult res;
  res.jobs = jobs.size();

  // The varied keys, in the order of the first job that has them.
  std::vector<std::string> keys;
  for (const auto& j : jobs)
    for (const auto& [k, v] : j.params.items())
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);

  // Index: one row per job.
  std::ostringstream csv;
  csv << "id,status";
  for (const auto& k : keys) csv << ',' << csvCell(k);
  csv << ",outputs,seconds,render_seconds,samples,samples_per_s,attempts,scene_hash\n";
  json index = json::array();
  static const char* stateNames[] = {"pending", "running", "done", "failed"};
  for (size_t i = 0; i < jobs.size(); ++i) {
    const Job& job = jobs[i];
    const JobView& v = views[i];
    const bool done = v.state == JobState::Done;
    res.done += done;
    // The renderer's own time (EXR attribute knit:render_time_s) where there is one.
    double renderSeconds = 0;
    for (const auto& out : job.outputs)
      if (done && fs::path(out).extension() == ".exr") {
        const std::string t = imageStringAttribute(farmDir / out, "knit:render_time_s");
        if (!t.empty()) renderSeconds = std::atof(t.c_str());
        break;
      }
    const double perS = done && job.samples > 0 ? job.samples / (renderSeconds > 0 ? renderSeconds : v.record.seconds) : 0;
    std::string outs;
    for (const auto& o : job.outputs) outs += (outs.empty() ? "" : ";") + o;
    csv << job.id << ',' << stateNames[int(v.state)];
    for (const auto& k : keys) csv << ',' << csvCell(job.params.contains(k) ? valueLabel(job.params[k]) : "");
    csv << ',' << csvCell(outs) << ',' << v.record.seconds << ',' << renderSeconds << ',' << job.samples << ',' << perS << ','
        << v.record.attempts << ',' << job.sceneHash << '\n';
    index.push_back({{"id", job.id}, {"status", stateNames[int(v.state)]}, {"params", job.params}, {"outputs", job.outputs},
                     {"seconds", v.record.seconds}, {"render_seconds", renderSeconds}, {"samples", job.samples},
                     {"samples_per_s", perS}, {"attempts", v.record.attempts}, {"scene_hash", job.sceneHash}});
  }
  writeFileAtomically(farmDir / "index.csv", csv.str());
  writeFileAtomically(farmDir / "index.json", index.dump(1) + "\n");

  // Contact sheet: tiles of equal size, a label of the varied values under each.
  struct Tile {
    OIIO::ImageBuf image;
    std::vector<std::string> label;
  };
  std::vector<Tile> tiles;
  int tileHeight = 0;
  for (size_t i = 0; i < jobs.size(); ++i) {
    Tile t;
    t.label.push_back(jobs[i].id);
    for (const auto& k : keys)
      if (jobs[i].params.contains(k)) t.label.push_back(shortKey(k) + " = " + valueLabel(jobs[i].params[k]));
    for (const auto& out : jobs[i].outputs) {
      if (fs::path(out).extension() != ".png" || views[i].state != JobState::Done) continue;
      OIIO::ImageBuf src((farmDir / out).string());
      if (!src.read(0, 0, true, OIIO::TypeDesc::FLOAT)) break;
      const int w = tileWidth, h = std::max(1, int(std::lround(double(src.spec().height) * w / src.spec().width)));
      t.image = OIIO::ImageBufAlgo::resize(src, "", 0, OIIO::ROI(0, w, 0, h, 0, 1, 0, 3));
      tileHeight = std::max(tileHeight, h);
      ++res.tiles;
      break;
    }
    tiles.push_back(std::move(t));
  }
  if (tileHeight == 0) tileHeight = tileWidth;
  size_t labelLines = 1;
  for (const auto& t : tiles) labelLines = std::max(labelLines, t.label.size());
  const int fontSize = 13, lineHeight = 16, pad = 6;
  const int cellW = tileWidth + 2 * pad, cellH = tileHeight + int(labelLines) * lineHeight + 2 * pad;
  const int cols = std::max(1, std::min<int>(int(tiles.size()), int(std::ceil(std::sqrt(double(tiles.size()))))));
  const int rows = int((tiles.size() + cols - 1) / cols);
  OIIO::ImageBuf sheet(OIIO::ImageSpec(cols * cellW, rows * cellH, 3, OIIO::TypeDesc::FLOAT));
  const float background[3] = {0.12f, 0.12f, 0.12f}, missing[3] = {0.35f, 0.35f, 0.35f}, ink[3] = {0.92f, 0.92f, 0.92f};
  OIIO::ImageBufAlgo::fill(sheet, background);
  bool fontOk = fs::exists(kFont);
  if (!fontOk) res.warnings.push_back(std::string("no font at ") + kFont + " (fonts-dejavu-core): tiles are not labelled");
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int x0 = int(i % cols) * cellW + pad, y0 = int(i / cols) * cellH + pad;
    if (tiles[i].image.initialized())
      OIIO::ImageBufAlgo::paste(sheet, x0, y0, 0, 0, tiles[i].image);
    else
      OIIO::ImageBufAlgo::fill(sheet, missing, OIIO::ROI(x0, x0 + tileWidth, y0, y0 + tileHeight, 0, 1, 0, 3));
    for (size_t l = 0; fontOk && l < tiles[i].label.size(); ++l) {
      const int y = y0 + tileHeight + int(l + 1) * lineHeight - 3;
      if (!OIIO::ImageBufAlgo::render_text(sheet, x0, y, tiles[i].label[l], fontSize, kFont, ink)) {
        res.warnings.push_back("labels not drawn: " + sheet.geterror());
        fontOk = false;
      }
    }
  }
  AtomicFile png(farmDir / "contact_sheet.png");
  OIIO::ImageBuf out = sheet;
  out.specmod().attribute("Software", "knitfarm collect");
  if (!out.write(png.tempPath().string(), OIIO::TypeDesc::UINT8, "png"))
    throw std::runtime_error((farmDir / "contact_sheet.png").string() + ": " + out.geterror());
  png.commit();
  return res;
}

}  // namespace knit::farm
