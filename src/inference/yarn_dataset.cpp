#include "inference/yarn_dataset.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <vector>

#include "core/atomic_file.h"
#include "core/random.h"
#include "farm/manifest.h"
#include "inference/yarn_labels.h"
#include "scene/scene.h"
#include "yarn/sampler.h"
#include "yarn/yarn_io.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace knit {

// 25 % of the seed's resolution (Fig. 5.14 shows it still learns) at 8 spp. A voxel render
// takes 10.2 s on one thread on average (7.6 s median, up to 78 s: the long loop flyaways of
// Table 5.B.1), a curve render 2.2 s, so 600 + 2 x 100 + 100 renders take about an hour on 2
// cores with two at once (measured 64 min, docs/YARN-INFERENCE.md).
YarnDatasetPreset YarnDatasetPreset::full() { return {600, 100, 100, 0.25, 8}; }

YarnDatasetPreset YarnDatasetPreset::ci() { return {6, 3, 3, 0.125, 2}; }

namespace {

// The photo set-up of scenes/yarn_photo.json: 24 x 7.2 mm at 2000 x 600 pixels.
constexpr double kFrameWidthMm = 24.0, kFovDeg = 6.87, kCameraDistanceMm = 60.0;
constexpr int kFullWidth = 2000, kFullHeight = 600;
// Sec. 5.6: networks see 1200 x 584 crops of the 2000 x 600 photos.
constexpr double kCropWidth = 1200.0 / 2000.0, kCropHeight = 584.0 / 600.0;

json vec3(double x, double y, double z) { return json::array({x, y, z}); }

json hsvToRgb(double h, double s, double v) {
  const double c = v * s, hp = h / 60.0, x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1));
  double r = 0, g = 0, b = 0;
  if (hp < 1) r = c, g = x;
  else if (hp < 2) r = x, g = c;
  else if (hp < 3) g = c, b = x;
  else if (hp < 4) g = x, b = c;
  else if (hp < 5) r = x, b = c;
  else r = c, b = x;
  return vec3(r + v - c, g + v - c, b + v - c);
}

}  // namespace

json yarnPhotoScene(const YarnParams& yarn, const PhotoConditions& c, int width, int height, int spp, uint64_t seed) {
  const json albedo = vec3(c.albedo[0], c.albedo[1], c.albedo[2]);
  return {
      {"camera", {{"position", vec3(0, c.offsetMm, kCameraDistanceMm)}, {"target", vec3(0, c.offsetMm, 0)},
                  {"up", vec3(-std::sin(c.tiltRad), std::cos(c.tiltRad), 0)}, {"fov_deg", kFovDeg},
                  {"resolution", {width, height}}}},
      {"integrator", {{"spp", spp}, {"max_depth", 64}, {"rr_depth", 4}, {"seed", seed % 1000003}}},
      {"lights", json::array({{{"type", "sphere"}, {"position", vec3(c.keyPosition[0], c.keyPosition[1], c.keyPosition[2])},
                               {"radius_mm", 12.0}, {"radiance", vec3(c.key, c.key, c.key)}},
                              {{"type", "sphere"}, {"position", vec3(35, -10, 40)}, {"radius_mm", 12.0},
                               {"radiance", vec3(2.5 * c.fill, 2.5 * c.fill, 2.6 * c.fill)}},
                              {{"type", "environment"}, {"radiance", vec3(c.environment, c.environment, c.environment)}}})},
      {"objects", json::array({{{"type", "straight_yarn"},
                                {"length_mm", 30.0},
                                {"yarn", json::parse(yarnParamsJson(yarn))},
                                {"albedo", albedo},
                                {"roughness", c.roughness},
                                {"voxel_size_mm", "auto"}}})}};
}

namespace {

/// One sample's conditions (Sec. 5.4.5: yarns rendered "in different conditions that we
/// expect to occur when considering photos of real yarns"). The seed gives no material
/// intervals (its Table 5.B.1 holds geometry only), so colour and roughness span what knitting
/// yarns show: any hue, from near-white to saturated, value 0.35-0.95; the fiber lobe's
/// roughness 0.15-0.4 (the fiber BSDF's range where highlights stay visible). Lights vary by
/// +-30 % (key) and +-50 % (fill) around the lab's, the key moves by up to 5 mm, the yarn runs
/// within 2 degrees of horizontal and 0.4 mm of the center.
PhotoConditions drawConditions(uint64_t seed) {
  Rng rng(seed, 0x59A2D5ull);
  PhotoConditions c;
  c.tiltRad = rng.uniform(-2.0, 2.0) * M_PI / 180;
  c.offsetMm = rng.uniform(-0.4, 0.4);
  c.key = 9.0 * rng.uniform(0.7, 1.3);
  c.fill = rng.uniform(0.5, 1.5);
  c.environment = 0.03 * rng.uniform(0.5, 2.0);
  const double kz = rng.uniform(-5, 5), ky = rng.uniform(-5, 5), kx = rng.uniform(-5, 5);  // drawn z first
  c.keyPosition = {-30 + kx, 25 + ky, 45 + kz};
  const double value = rng.uniform(0.35, 0.95), sat = rng.uniform(0.05, 0.85), hue = rng.uniform(0, 360);
  const json a = hsvToRgb(hue, sat, value);
  c.albedo = {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
  c.roughness = rng.uniform(0.15, 0.4);
  return c;
}

json labelTable() {
  json t = json::array();
  for (const auto& l : yarnLabels())
    t.push_back({{"key", l.key}, {"symbol", l.symbol}, {"group", groupName(l.group)}, {"integer", l.integer},
                 {"lo", l.lo}, {"hi", l.hi}});
  return t;
}

}  // namespace

YarnDatasetSummary writeYarnDataset(const fs::path& dir, const YarnDatasetPreset& preset, uint64_t seed) {
  YarnDatasetSummary sum;
  sum.width = int(std::lround(kFullWidth * preset.scale));
  sum.height = int(std::lround(kFullHeight * preset.scale));
  const int cropW = int(std::lround(sum.width * kCropWidth)), cropH = int(std::lround(sum.height * kCropHeight));
  fs::create_directories(dir);
  std::vector<farm::Job> jobs;
  struct Split {
    const char* name;
    uint64_t stream;  ///< the split's random stream
    int count;
    bool labelled, voxels, curves;
  };
  // The small splits first, so that a dataset stopped part-way already holds its validation
  // and unlabelled images and trains on the training images rendered so far.
  const Split splits[] = {{"val", 2, preset.val, true, true, true},
                          {"unlabeled", 3, preset.unlabeled, false, false, true},
                          {"train", 1, preset.train, true, true, false}};
  for (const Split& sp : splits) {
    for (int i = 0; i < sp.count; ++i) {
      const uint64_t sampleSeed = deriveSeed(deriveSeed(seed, sp.stream), uint64_t(i));
      const YarnParams yarn = sampleYarnParams(deriveSeed(sampleSeed, 1));
      const uint64_t photoSeed = deriveSeed(sampleSeed, 2);
      const json scene = yarnPhotoScene(yarn, drawConditions(photoSeed), sum.width, sum.height, preset.spp, photoSeed);
      char name[16];
      std::snprintf(name, sizeof name, "%04d", i);
      const fs::path rel = fs::path(sp.name) / name;
      const std::string sceneText = scene.dump(2) + "\n";
      const Scene parsed = parseScene(sceneText, (dir / rel / "scene.json").string());
      fs::create_directories(dir / rel);
      writeFileAtomically(dir / rel / "scene.json", sceneText);
      if (sp.labelled) {
        json labels = json::object(), raw = json::object();
        for (const auto& l : yarnLabels()) {
          labels[l.key] = normalizeLabel(l, l.get(yarn));
          raw[l.key] = l.get(yarn);
        }
        const json label = {{"split", sp.name}, {"index", i}, {"ply_count", yarn.plyCount},
                            {"labels", labels}, {"values", raw}, {"yarn", json::parse(yarnParamsJson(yarn))}};
        writeFileAtomically(dir / rel / "label.json", label.dump(2) + "\n");
      }
      for (int curves = 0; curves < 2; ++curves) {
        if (curves ? !sp.curves : !sp.voxels) continue;
        const std::string stem = (rel / (curves ? "photo_curves" : "photo")).string();
        farm::Job job;
        job.id = std::string(sp.name) + "_" + name + (curves ? "_curves" : "");
        job.command = {"knitrender", (rel / "scene.json").string(), "-o", stem + ".exr", "--png", stem + ".png", "-q"};
        if (curves) job.command.push_back("--curves");
        job.inputs = {(rel / "scene.json").string()};
        job.outputs = {stem + ".exr", stem + ".png"};
        job.hashedOutputs = job.outputs;
        job.sceneHash = farm::hashHex(parsed.hash);
        job.params = {{"/split", sp.name}, {"/index", i}, {"/curves", bool(curves)}};
        job.threadsFlag = "--threads";
        job.samples = double(preset.spp) * sum.width * sum.height;
        jobs.push_back(std::move(job));
      }
    }
  }
  const json meta = {{"format", "knitwear-yarn-dataset"},
                     {"version", 1},
                     {"seed", seed},
                     {"scale", preset.scale},
                     {"spp", preset.spp},
                     {"image_size", {sum.width, sum.height}},
                     {"crop_size", {cropW, cropH}},
                     {"mm_per_pixel", kFrameWidthMm / sum.width},
                     {"splits", {{"train", preset.train}, {"val", preset.val}, {"unlabeled", preset.unlabeled}}},
                     {"ply_classes", {kMinPlies, kMaxPlies}},
                     {"labels", labelTable()}};
  writeFileAtomically(dir / "dataset.json", meta.dump(2) + "\n");
  farm::writeManifest(dir, jobs);
  sum.jobs = int(jobs.size());
  return sum;
}

}  // namespace knit
