// Yarn parameters from a yarn photo (Sec. 5.5-5.6): the networks trained by training/yarn and
// exported to ONNX, run through the ONNX Runtime C API (knit::OnnxModel) with the training's
// preprocessing: the photo at the dataset's scale (mm per pixel), a centered crop of the
// networks' input size, RGB mapped to 2 v / 255 - 1.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "yarn/yarn_params.h"

namespace knit {

/// One exported network as its NAME.json (written by training/yarn/train.py) describes it.
struct YarnNetwork {
  std::string name, kind;      ///< kind: reg, reg_latent, reg_ae, param or flyaway
  std::filesystem::path file;  ///< NAME.onnx
  struct Output {
    std::string key;
    double lo, hi;
    bool integer;
  };
  std::vector<Output> outputs;  ///< normalized labels, in the network's output order
  int plyOffset = -1, plyCount = 0, plyFirst = 2;  ///< ply-count logits after the labels (Sec. 5.5.1)
  int width = 0, height = 0;   ///< input crop
  int imageWidth = 0, imageHeight = 0;
  double mmPerPixel = 0;
};

/// Every NAME.json in `dir`. Throws knit::InputError naming the file and key of a malformed
/// entry, a missing ONNX file, networks that disagree on their input, or a directory without any.
std::vector<YarnNetwork> loadYarnNetworks(const std::filesystem::path& dir);

struct YarnInferenceOptions {
  std::string raw = "reg";  ///< the network for the raw yarn (reg, reg_latent, reg_ae)
  bool perParameter = true; ///< per-parameter networks replace their label (Table 5.2's best)
  double photoMmPerPixel = 0;  ///< 0: the photo is at the networks' scale already
  int threads = 0;
};

struct YarnInference {
  YarnParams yarn;
  std::map<std::string, std::string> source;  ///< yarn key -> network that set it ("default")
  std::map<std::string, std::vector<float>> outputs;  ///< raw network outputs, by network
  std::vector<unsigned char> rgb;  ///< the photo at the networks' scale, RGB, row-major
  int width = 0, height = 0;
  double seconds = 0;  ///< preprocessing and every network
};

/// Infers a yarn from a photo. Throws knit::InputError for an unreadable photo, one smaller
/// than the input crop, or a network whose input or output size does not match its NAME.json.
YarnInference inferYarn(const std::filesystem::path& photo, const std::vector<YarnNetwork>& networks,
                        const YarnInferenceOptions& options);

}  // namespace knit

#include <array>

#include "core/progress.h"

namespace knit {

/// Renders the inferred yarn in the photo set-up of the dataset (scenes/yarn_photo.json's lab,
/// at the networks' image size) and writes the photo above the render, each labelled, as a PNG
/// (atomically). Reflectance is not inferred (nor was it in the seed, Fig. 5.15): `albedo` and
/// `roughness` are the render's.
void writeSideBySide(const std::filesystem::path& png, const YarnInference& inference, const YarnNetwork& network,
                     int spp, const std::array<double, 3>& albedo, double roughness, int threads,
                     const ProgressFn& progress);

}  // namespace knit
