#include "analysis/scan_output.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

#include "core/atomic_file.h"
#include "stitch/pattern_io.h"

namespace knit {

namespace {

using json = nlohmann::json;

void writeImage(const std::filesystem::path& file, const cv::Mat& img) {
  AtomicFile out(file);
  if (!cv::imwrite(out.tempPath().string(), img)) throw std::runtime_error(file.string() + ": write failed");
  out.commit();
}

/// Type colours (BGR) as the paper's Fig. 2: knit orange, purl blue, then others.
cv::Scalar typeColor(int t) {
  static const cv::Scalar c[] = {{0, 140, 255}, {230, 120, 30}, {60, 200, 60}, {180, 60, 200}, {40, 220, 220}};
  return c[t % 5];
}

cv::Mat toBgr8(const cv::Mat& img32) {
  cv::Mat out;
  img32.convertTo(out, CV_8UC3, 255.0);
  return out;
}

cv::Mat heatmap(const cv::Mat& score) {
  cv::Mat g;
  score.convertTo(g, CV_8U, 255.0);
  cv::Mat c;
  cv::applyColorMap(g, c, cv::COLORMAP_INFERNO);
  return c;
}

/// The merged map: each pixel its type's colour, brightness its likelihood (Fig. 2, right).
cv::Mat labelMap(const MergedLikelihood& m) {
  cv::Mat out(m.score.size(), CV_8UC3);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const cv::Scalar c = typeColor(m.label.at<uint8_t>(y, x));
      const float s = std::clamp(m.score.at<float>(y, x), 0.f, 1.f);
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(uint8_t(c[0] * s), uint8_t(c[1] * s), uint8_t(c[2] * s));
    }
  return out;
}

/// The aligned photo with the stitch centres (dots in their type's colour, a white ring where
/// error correction changed the type) and lines between neighbours in rows and columns.
cv::Mat gridOverlay(const ScanResult& r) {
  cv::Mat img = toBgr8(r.aligned);
  const StitchGrid& g = r.grid;
  const bool full = int(g.centers.size()) == g.rows * g.cols && g.rows > 0 && !g.labels.empty();
  auto at = [&](int row, int col) { return g.centers[size_t(row) * g.cols + col]; };
  if (full) {
    for (int i = 0; i < g.rows; ++i)
      for (int j = 0; j < g.cols; ++j) {
        if (j + 1 < g.cols) cv::line(img, at(i, j), at(i, j + 1), cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
        if (i + 1 < g.rows) cv::line(img, at(i, j), at(i + 1, j), cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      }
  }
  const int rad = std::max(3, int(std::min(g.extent.w, g.extent.h) / 8));
  for (size_t k = 0; k < g.centers.size(); ++k) {
    const int label = full ? g.labels[k] : 0;
    cv::circle(img, g.centers[k], rad, full ? typeColor(label) : cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
    cv::circle(img, g.centers[k], rad, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  if (full)
    for (int k : r.repeat.correctedCells) cv::circle(img, g.centers[size_t(k)], rad * 2, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  for (size_t t = 0; t < r.templates.size(); ++t) cv::rectangle(img, r.templates[t], typeColor(r.templateTypes[t]), 2);
  return img;
}

json rowsJson(const ScanResult& r, const std::vector<int>& labels, int rows, int cols) {
  json a = json::array();  // bottom row first, as pattern JSON
  for (int i = 0; i < rows; ++i) {
    std::string s;
    for (int j = 0; j < cols; ++j) s += char(std::toupper(r.types[labels[size_t(i) * cols + j]][0]));
    a.push_back(s);
  }
  return a;
}

json reportJson(const std::string& photo, const ScanResult& r, const ScanOptions& o) {
  json j;
  j["photo"] = photo;
  j["method"] = matchMethodName(o.match.method);
  j["grid_method"] = o.greedyGrid ? "greedy" : "ilp";
  j["scale"] = o.scale;
  j["angle_deg"] = r.alignment.angleDeg;
  {
    json al = {{"method", alignmentMethodName(r.alignment.method)},
               {"angle_deg", r.alignment.angleDeg},
               {"uncertainty_deg", r.alignment.uncertaintyDeg >= 0 ? json(r.alignment.uncertaintyDeg) : json(nullptr)}};
    if (r.alignment.method == AlignmentMethod::Lattice) {
      al["row_step_px"] = {r.alignment.rowStep.x, r.alignment.rowStep.y};
      al["column_step_px"] = {r.alignment.columnStep.x, r.alignment.columnStep.y};
    }
    json tried = json::array();
    for (const auto& t : r.anglesTried)
      tried.push_back({{"angle_deg", t.angleDeg}, {"grid_found", t.gridFound}, {"grid_score", t.gridScore}, {"chosen", t.chosen}});
    al["angles_tried"] = tried;
    j["alignment"] = al;
  }
  j["aligned_size"] = {r.aligned.cols, r.aligned.rows};
  json t = json::array();
  for (size_t i = 0; i < r.templates.size(); ++i)
    t.push_back({{"type", r.types[size_t(r.templateTypes[i])]},
                 {"rect_aligned", {r.templates[i].x, r.templates[i].y, r.templates[i].width, r.templates[i].height}}});
  j["templates"] = t;
  auto strip = [](const StripCount& s) {
    const StripSolution* b = s.best();
    json o = {{"count", b ? b->count : 0}, {"normalized_objective", b ? b->normalizedObjective : 0.0}, {"seconds", s.seconds}};
    json obj = json::array();
    json gaps = json::array();
    for (const auto& sol : s.solutions) {
      obj.push_back({sol.count, sol.normalizedObjective});
      gaps.push_back({sol.count, std::isfinite(sol.gapLevel) ? json(sol.gapLevel) : json(nullptr)});
    }
    o["objective_per_count"] = obj;
    o["gap_level_per_count"] = gaps;  // the strip's mean likelihood half-way between its centres
    return o;
  };
  j["columns_strip"] = strip(r.columnsStrip);
  j["rows_strip"] = strip(r.rowsStrip);
  j["columns_strip"]["every_pixel"] = r.stripsEveryPixel[0];
  j["rows_strip"]["every_pixel"] = r.stripsEveryPixel[1];
  for (int axis = 0; axis < 2; ++axis) {
    const CountChoice& c = r.countChoice[axis];
    j[axis == 0 ? "columns_strip" : "rows_strip"]["count_choice"] = {
        {"lattice_pitch_map_px", c.latticePitch}, {"off_lattice", c.offLattice}, {"edge_stitches_added", c.edgeStitches}};
  }
  const StitchGrid& g = r.grid;
  j["grid"] = {{"rows", g.rows},
               {"cols", g.cols},
               {"stitch_width_px", g.extent.w},
               {"stitch_height_px", g.extent.h},
               {"u_w", g.extent.uw},
               {"u_h", g.extent.uh},
               {"ilp",
                {{"status", ilpStatusText(g.ilp.status)},
                 {"variables", g.ilp.variables},
                 {"constraints", g.ilp.constraints},
                 {"nonzeros", g.ilp.nonzeros},
                 {"objective", g.ilp.objective},
                 {"unmet_rows", g.ilp.unmetRows},
                 {"seconds", g.ilp.seconds}}}};
  j["grid"]["strategy"] = gridStrategyName(r.gridStrategy);
  if (r.typeReading.applied)
    j["grid"]["type_reading"] = {{"from", "the photo's own stitches"},
                                 {"start", r.typeReading.start},
                                 {"changed", r.typeReading.changed},
                                 {"log_likelihood", r.typeReading.logLikelihood}};
  else
    j["grid"]["type_reading"] = {{"from", "the maps"}, {"reason", r.typeReading.reason}};
  j["grid"]["edge_lines_added"] = {{"rows_below", r.edgeLines[0]}, {"rows_above", r.edgeLines[1]},
                                   {"columns_left", r.edgeLines[2]}, {"columns_right", r.edgeLines[3]}};
  {
    json at = json::array();
    for (const auto& a : r.gridAttempts)
      at.push_back({{"strategy", gridStrategyName(a.strategy)},
                    {"cols", a.cols},
                    {"rows", a.rows},
                    {"min_uncertainty", a.minUncertainty},
                    {"dense_candidates", a.denseCandidates},
                    {"status", ilpStatusText(a.status)},
                    {"seconds", a.seconds}});
    j["grid_attempts"] = at;
  }
  json centers = json::array();
  for (const auto& c : g.centers) centers.push_back({c.x, c.y});
  j["grid"]["centers_aligned_px"] = centers;
  if (int(g.labels.size()) == g.rows * g.cols && g.rows > 0) {
    j["grid"]["recovered"] = rowsJson(r, g.labels, g.rows, g.cols);
    if (!r.repeat.repeat.empty()) {
      const RepeatResult& p = r.repeat;
      j["grid"]["corrected"] = rowsJson(r, p.corrected.labels, g.rows, g.cols);
      json cells = json::array();
      for (int k : p.correctedCells) cells.push_back({k / g.cols, k % g.cols});
      j["repeat"] = {{"rows", p.rows},
                     {"cols", p.cols},
                     {"hamming_distance", p.distance},
                     {"corrected_cells", cells},
                     {"start_row", p.startRow},
                     {"start_col", p.startCol},
                     {"symmetric_along_x", p.symmetric},
                     {"type_changes", p.typeChanges},
                     {"chart", rowsJson(r, p.startedRepeat, p.rows, p.cols)}};
    }
  }
  json st = json::object();
  for (const auto& [name, s] : r.stageSeconds) st[name] = s;
  j["stage_seconds"] = st;
  if (r.templatePhase) {
    const TemplatePhase& t = *r.templatePhase;
    if (t.checked)
      j["template_phase"] = {{"residual", {{"here", t.residual[0]}, {"across", t.residual[1]}, {"up", t.residual[2]}, {"both", t.residual[3]}}},
                             {"gain_across", t.gain},
                             {"shifted_across", t.shifted},
                             {"rescan_residual", t.rescanResidual < 0 ? json(nullptr) : json(t.rescanResidual)},
                             {"outcome", t.outcome.empty() ? json(nullptr) : json(t.outcome)}};
    else
      j["template_phase"] = {{"checked", false}, {"reason", t.reason}};
  }
  j["warnings"] = r.warnings;
  j["failure"] = r.failure.empty() ? json(nullptr) : json(r.failure);
  return j;
}

}  // namespace

Pattern scannedPattern(const ScanResult& r) {
  std::vector<Stitch> types;
  for (const auto& t : r.types) {
    if (t == "knit") types.push_back(Stitch::Knit);
    else if (t == "purl") types.push_back(Stitch::Purl);
    else throw std::invalid_argument("stitch type '" + t + "' has no pattern form (knit and purl only)");
  }
  const RepeatResult& p = r.repeat;
  Pattern rep;
  rep.rows = p.rows, rep.cols = p.cols;
  for (int v : p.startedRepeat) rep.cells.push_back(types[size_t(v)]);
  return rep.tiled(r.grid.rows, r.grid.cols);
}

cv::Mat chartImage(const Pattern& p) {
  const int s = 24, margin = 44, keyH = 84;
  const int W = std::max(p.cols * s + 2 * margin, 420), H = p.rows * s + 2 * margin + keyH;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const int x0 = (W - p.cols * s) / 2, y0 = margin;
  auto cell = [&](int row, int col) { return cv::Rect(x0 + col * s, y0 + (p.rows - 1 - row) * s, s, s); };
  const cv::Scalar ink(40, 40, 40);
  for (int i = 0; i < p.rows; ++i)
    for (int j = 0; j < p.cols; ++j) {
      const cv::Rect c = cell(i, j);
      cv::rectangle(img, c, cv::Scalar(160, 160, 160), 1);
      if (p.at(i, j) == Stitch::Purl) cv::circle(img, (c.tl() + c.br()) / 2, s / 6, ink, cv::FILLED, cv::LINE_AA);
    }
  // Row numbers where each row starts: RS rows (odd) on the right; flat WS rows on the left.
  for (int i = 0; i < p.rows; ++i) {
    const cv::Rect c = cell(i, 0);
    const bool right = p.inTheRound || i % 2 == 0;
    const std::string n = std::to_string(i + 1);
    const int x = right ? x0 + p.cols * s + 6 : x0 - 6 - int(n.size()) * 9;
    cv::putText(img, n, cv::Point(x, c.y + s - 7), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
  }
  // The repeat, anchored at the bottom left.
  const int rh = p.repeatHeight(), rw = p.repeatWidth();
  cv::rectangle(img, cv::Point(x0, y0 + (p.rows - rh) * s), cv::Point(x0 + rw * s, y0 + p.rows * s), cv::Scalar(30, 30, 220), 3);
  // Key.
  const int ky = y0 + p.rows * s + 28;
  cv::rectangle(img, cv::Rect(margin, ky - 14, 16, 16), cv::Scalar(160, 160, 160), 1);
  cv::putText(img, p.inTheRound ? "knit" : "knit on RS, purl on WS", cv::Point(margin + 24, ky), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1,
              cv::LINE_AA);
  cv::rectangle(img, cv::Rect(margin, ky + 8, 16, 16), cv::Scalar(160, 160, 160), 1);
  cv::circle(img, cv::Point(margin + 8, ky + 16), 4, ink, cv::FILLED, cv::LINE_AA);
  cv::putText(img, p.inTheRound ? "purl" : "purl on RS, knit on WS", cv::Point(margin + 24, ky + 22), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink,
              1, cv::LINE_AA);
  cv::rectangle(img, cv::Rect(margin, ky + 30, 16, 16), cv::Scalar(30, 30, 220), 3);
  cv::putText(img, "repeat", cv::Point(margin + 24, ky + 44), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
  return img;
}

std::vector<std::filesystem::path> scanOutputFiles(const std::filesystem::path& dir, const std::vector<std::string>& types) {
  std::vector<std::filesystem::path> files;
  for (const auto& t : types) files.push_back(dir / ("likelihood_" + t + ".png"));
  for (const char* f : {"likelihood_max.png", "grid_overlay.png", "pattern.json", "chart.svg", "chart.png", "instructions.txt",
                        "pattern.k", "report.json"})
    files.push_back(dir / f);
  return files;
}

// Writes the files scanOutputFiles names (keep the two in step).
void writeScanOutputs(const std::filesystem::path& dir, const std::string& photoName, const ScanResult& r,
                      const ScanOptions& o, bool debug) {
  std::filesystem::create_directories(dir);
  const bool maps = !r.maps.empty() && (r.ok() || debug);
  if (maps) {
    for (size_t t = 0; t < r.maps.size(); ++t) writeImage(dir / ("likelihood_" + r.types[t] + ".png"), heatmap(r.maps[t]));
    writeImage(dir / "likelihood_max.png", labelMap(r.merged));
  }
  if (!r.grid.centers.empty() && (r.ok() || debug)) writeImage(dir / "grid_overlay.png", gridOverlay(r));
  if (r.ok()) {
    // knitscan refuses types other than knit and purl up front (scannedPattern throws for them).
    const Pattern p = scannedPattern(r);
    const std::string title = "knitscan: " + std::filesystem::path(photoName).filename().string();
    savePattern(dir / "pattern.json", p);
    savePattern(dir / "chart.svg", p, title);
    writeImage(dir / "chart.png", chartImage(p));
    savePattern(dir / "instructions.txt", p);
    savePattern(dir / "pattern.k", p);
  }
  writeFileAtomically(dir / "report.json", reportJson(photoName, r, o).dump(2) + "\n");
}

}  // namespace knit
