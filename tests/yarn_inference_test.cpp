// Yarn inference (Sec. 5.4-5.6): the label table, the dataset's determinism and its photo
// set-up, and the exported networks of tests/yarn/make_models.sh (the CTest fixture
// yarn_models) run by ONNX Runtime as OpenCV's dnn module runs them, and inferred into valid yarns.
#include <gtest/gtest.h>

#include <opencv2/dnn.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "inference/yarn_dataset.h"
#include "inference/yarn_inference.h"
#include "inference/yarn_labels.h"
#include "neural/onnx_model.h"
#include "scene/scene.h"
#include "yarn/sampler.h"
#include "yarn/yarn_io.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace knit;

namespace {
const fs::path kPipeline = YARN_PIPELINE_DIR;

std::string slurp(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/yarn-inference-test.XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path); }
};
}  // namespace

TEST(YarnLabels, EveryLabelMapsItsTableIntervalOntoTheUnitInterval) {
  int raw = 0, fly = 0;
  for (const auto& l : yarnLabels()) {
    double lo, hi;
    ASSERT_TRUE(tableInterval(l.key, lo, hi)) << l.key;
    EXPECT_EQ(lo, l.lo);
    EXPECT_EQ(hi, l.hi);
    EXPECT_DOUBLE_EQ(normalizeLabel(l, l.lo), 0);
    EXPECT_DOUBLE_EQ(normalizeLabel(l, l.hi), 1);
    const double mid = 0.5 * (l.lo + l.hi);
    EXPECT_NEAR(denormalizeLabel(l, normalizeLabel(l, mid)), mid, 1e-12 * std::abs(mid) + 1e-15);
    EXPECT_EQ(denormalizeLabel(l, 1.7), l.hi) << "a network's overshoot is clamped to Table 5.B.1";
    EXPECT_EQ(denormalizeLabel(l, -0.3), l.lo);
    (l.group == LabelGroup::Raw ? raw : fly)++;
  }
  // Table 5.2's rows (m, t_x, t_y, alpha, r_x, r_y, alpha_ply, R_ply; n is a class) and
  // Table 5.A.2's columns.
  EXPECT_EQ(raw, 8);
  EXPECT_EQ(fly, 10);
}

TEST(YarnLabels, SetThenGetReturnsTheValueForEveryLabel) {
  YarnParams p = sampleYarnParams(5);
  for (const auto& l : yarnLabels()) {
    const double v = l.integer ? std::round(0.3 * l.lo + 0.7 * l.hi) : 0.3 * l.lo + 0.7 * l.hi;
    l.set(p, v);
    EXPECT_DOUBLE_EQ(l.get(p), v) << l.key;
  }
}

TEST(YarnDataset, SameSeedSameFilesOtherSeedOtherYarns) {
  TempDir a, b, c;
  const YarnDatasetPreset p = YarnDatasetPreset::ci();
  const YarnDatasetSummary s = writeYarnDataset(a.path, p, 11);
  writeYarnDataset(b.path, p, 11);
  writeYarnDataset(c.path, p, 12);
  // train: voxels; val: voxels and curves; unlabeled: curves.
  EXPECT_EQ(s.jobs, p.train + 2 * p.val + p.unlabeled);
  EXPECT_EQ(slurp(a.path / "jobs.jsonl"), slurp(b.path / "jobs.jsonl"));
  EXPECT_EQ(slurp(a.path / "train/0000/scene.json"), slurp(b.path / "train/0000/scene.json"));
  EXPECT_NE(slurp(a.path / "train/0000/label.json"), slurp(c.path / "train/0000/label.json"));
  EXPECT_FALSE(fs::exists(a.path / "unlabeled/0000/label.json")) << "the other domain's images carry no labels";
  const json meta = json::parse(slurp(a.path / "dataset.json"));
  EXPECT_EQ(meta["image_size"], json({250, 75}));
  EXPECT_EQ(meta["crop_size"], json({150, 73})) << "Sec. 5.6's 1200x584 of 2000x600, scaled";
  EXPECT_EQ(meta["labels"].size(), yarnLabels().size());
}

TEST(YarnDataset, LabelsAreTheSceneYarnsNormalizedAndInsideTheirIntervals) {
  TempDir d;
  const YarnDatasetPreset p = YarnDatasetPreset::ci();
  writeYarnDataset(d.path, p, 4);
  for (const char* split : {"train", "val"})
    for (int i = 0; i < (std::string(split) == "train" ? p.train : p.val); ++i) {
      char name[8];
      std::snprintf(name, sizeof name, "%04d", i);
      const fs::path dir = d.path / split / name;
      const Scene scene = loadScene(dir / "scene.json");
      const json label = json::parse(slurp(dir / "label.json"));
      const YarnParams& y = scene.object.yarn;
      EXPECT_EQ(label["ply_count"].get<int>(), y.plyCount);
      EXPECT_GE(y.plyCount, kMinPlies);
      EXPECT_LE(y.plyCount, kMaxPlies);
      for (const auto& l : yarnLabels()) {
        const double v = label["labels"][l.key].get<double>();
        EXPECT_GE(v, 0) << dir << " " << l.key;
        EXPECT_LE(v, 1) << dir << " " << l.key;
        EXPECT_NEAR(denormalizeLabel(l, v), l.get(y), 1e-9 * (l.hi - l.lo)) << dir << " " << l.key;
      }
    }
}

TEST(YarnDataset, ThePhotoSetUpIsTheLabOfScenesYarnPhoto) {
  const Scene lab = loadScene("../scenes/yarn_photo.json");
  const Scene ours = parseScene(yarnPhotoScene(lab.object.yarn, PhotoConditions{}, 2000, 600, 16, 11).dump(), "ours");
  EXPECT_EQ(ours.camera.position, lab.camera.position);
  EXPECT_EQ(ours.camera.target, lab.camera.target);
  EXPECT_DOUBLE_EQ(ours.camera.fovDeg, lab.camera.fovDeg);
  EXPECT_EQ(ours.camera.width, lab.camera.width);
  ASSERT_EQ(ours.lights.size(), lab.lights.size());
  for (size_t i = 0; i < lab.lights.size(); ++i) {
    EXPECT_EQ(ours.lights[i].position, lab.lights[i].position) << i;
    EXPECT_TRUE((ours.lights[i].color - lab.lights[i].color).abs().maxCoeff() < 1e-9) << i;
  }
  EXPECT_DOUBLE_EQ(ours.object.lengthMm, lab.object.lengthMm);
}

// ---------------------------------------------------------------------------------------
// The fixture's networks (tests/yarn/make_models.sh).

TEST(YarnNetworks, OnnxRuntimeAgreesWithOpenCvDnn) {
  const auto nets = loadYarnNetworks(kPipeline / "models");
  const cv::Mat bgr = cv::imread((kPipeline / "dataset/val/0000/photo.png").string());
  ASSERT_FALSE(bgr.empty());
  for (const auto& n : nets) {
    if (n.name != "reg" && n.name != "flyaway") continue;
    cv::Mat crop = bgr(cv::Rect((bgr.cols - n.width) / 2, (bgr.rows - n.height) / 2, n.width, n.height));
    // The training's map: RGB, 2 v / 255 - 1, planar.
    cv::Mat blob = cv::dnn::blobFromImage(crop, 2.0 / 255.0, cv::Size(), cv::Scalar(127.5, 127.5, 127.5), true, false);
    cv::dnn::Net net = cv::dnn::readNetFromONNX(n.file.string());
    net.setInput(blob);
    const cv::Mat cvOut = net.forward().reshape(1, 1);
    OnnxModel model(n.file);
    std::vector<float> ortOut(model.outputSize());
    model.run(blob.ptr<float>(), 1, ortOut.data());
    ASSERT_EQ(size_t(cvOut.total()), ortOut.size()) << n.name;
    double worst = 0;
    for (size_t i = 0; i < ortOut.size(); ++i) worst = std::max(worst, double(std::abs(cvOut.at<float>(0, int(i)) - ortOut[i])));
    EXPECT_LE(worst, 1e-4) << n.name;
  }
}

TEST(YarnNetworks, InferenceGivesAValidYarnWithEveryLabelFromItsNetwork) {
  const auto nets = loadYarnNetworks(kPipeline / "models");
  const YarnInference r = inferYarn(kPipeline / "dataset/val/0001/photo.png", nets, {});
  for (const auto& issue : checkYarnParams(r.yarn)) EXPECT_FALSE(issue.fatal) << issue.key << ": " << issue.message;
  EXPECT_EQ(r.source.at("ply_pitch_mm"), "param_ply_pitch_mm");
  EXPECT_EQ(r.source.at("fiber_pitch_mm"), "param_fiber_pitch_mm");
  EXPECT_EQ(r.source.at("fibers_per_ply"), "reg");
  EXPECT_EQ(r.source.at("ply_count"), "reg");
  EXPECT_EQ(r.source.at("hair_length_mm"), "flyaway");
  YarnInferenceOptions rawOnly;
  rawOnly.perParameter = false;
  rawOnly.raw = "reg_ae";
  const YarnInference r2 = inferYarn(kPipeline / "dataset/val/0001/photo.png", nets, rawOnly);
  EXPECT_EQ(r2.source.at("ply_pitch_mm"), "reg_ae");
  // The same photo at twice the scale, resampled to the networks' (2x2 means), is read.
  cv::Mat big;
  cv::resize(cv::imread((kPipeline / "dataset/val/0001/photo.png").string()), big, cv::Size(), 2, 2, cv::INTER_NEAREST);
  TempDir t;
  cv::imwrite((t.path / "big.png").string(), big);
  YarnInferenceOptions scaled;
  scaled.photoMmPerPixel = nets[0].mmPerPixel / 2;
  const YarnInference r3 = inferYarn(t.path / "big.png", nets, scaled);
  EXPECT_EQ(r3.width, r.width);
  EXPECT_EQ(r3.rgb, r.rgb) << "nearest-neighbour doubling undone exactly by the 2x2 mean";
}
