// The synthetic yarn database of Sec. 5.4.5: yarns drawn by the Appendix 5.B sampler, each
// rendered in the photo set-up of scenes/yarn_photo.json (the seed's lab, Fig. 5.10) with a
// drawn colour, roughness, lighting and framing, and written as a batch-farm job list so that
// `knitfarm run` renders it and `knitfarm resume` continues it.
//
// Splits: `train` (labelled, the voxel medium), `val` (labelled, rendered twice: by the voxel
// medium and by the explicit fiber-curve reference, which stands in for real photographs, the
// other domain of the domain-gap study), and `unlabeled` (other yarns, curve renders only, no
// labels: the "real" images of Reg_latent and Reg^ae).
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>

#include "yarn/yarn_params.h"

namespace knit {

struct YarnDatasetPreset {
  int train = 0, val = 0, unlabeled = 0;
  double scale = 0.25;  ///< of the seed's 2000x600 photos (12 um per pixel at 1)
  int spp = 8;
  static YarnDatasetPreset full();  ///< about an hour on 2 cores (docs/YARN-INFERENCE.md)
  static YarnDatasetPreset ci();    ///< a few tiny images for the end-to-end test
};

/// What varies between the photos of the set-up; the defaults are scenes/yarn_photo.json's lab.
struct PhotoConditions {
  double tiltRad = 0, offsetMm = 0;  ///< the yarn's angle to the horizontal, its vertical offset
  double key = 9, fill = 1, environment = 0.03;  ///< key radiance, fill scale, ambient radiance
  std::array<double, 3> keyPosition = {-30, 25, 45};
  std::array<double, 3> albedo = {0.6, 0.6, 0.6};
  double roughness = 0.25;
};

/// The photo set-up's scene around a yarn: 24 x 7.2 mm framed at width x height pixels.
nlohmann::json yarnPhotoScene(const YarnParams& yarn, const PhotoConditions& c, int width, int height, int spp,
                              uint64_t seed);

struct YarnDatasetSummary {
  int jobs = 0;
  int width = 0, height = 0;
};

/// Writes DIR/dataset.json (preset, image and crop size, mm per pixel, the label table),
/// DIR/SPLIT/NNNN/{scene.json,label.json} and DIR/jobs.jsonl. Every scene is read back by
/// knitrender's parser first. The same arguments give the same files, so a job already
/// rendered stays done.
YarnDatasetSummary writeYarnDataset(const std::filesystem::path& dir, const YarnDatasetPreset& preset, uint64_t seed);

}  // namespace knit
