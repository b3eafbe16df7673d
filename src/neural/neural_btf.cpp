#include "neural/neural_btf.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"
#include "neural/latents.h"
#include "neural/onnx_model.h"

namespace knit {

NeuralBtf::NeuralBtf(const std::filesystem::path& dir, int threads) {
  const std::filesystem::path descFile = dir / "btf.json";
  const std::string name = descFile.string();
  const nlohmann::json j = parseJson(readTextFile(descFile, "neural BTF description"), name);
  if (!j.is_object() || j.value("format", "") != "knit-neural-btf-1")
    throw InputError(name, "/format", "expected \"knit-neural-btf-1\" (training/latent/neuralbtf.py export_model)");
  latent_ = int(jsonInteger(j.value("latent", nlohmann::json()), name, "/latent", 1, 4096));
  const nlohmann::json& t = j.contains("texels") ? j["texels"] : nlohmann::json();
  const nlohmann::json& mm = j.contains("texel_mm") ? j["texel_mm"] : nlohmann::json();
  if (!t.is_array() || t.size() != 2) throw InputError(name, "/texels", "expected [nx, ny]");
  if (!mm.is_array() || mm.size() != 2 || !mm[0].is_number() || !mm[1].is_number() || !(mm[0].get<double>() > 0) ||
      !(mm[1].get<double>() > 0))
    throw InputError(name, "/texel_mm", "expected [x, y], two positive sizes in mm");
  nx_ = int(jsonInteger(t[0], name, "/texels/0", 1, 1 << 16));
  ny_ = int(jsonInteger(t[1], name, "/texels/1", 1, 1 << 16));
  const nlohmann::json& ts = j.contains("tile_stitches") ? j["tile_stitches"] : nlohmann::json();
  if (!ts.is_array() || ts.size() != 2) throw InputError(name, "/tile_stitches", "expected [columns, rows] of the tile");
  tileCols_ = int(jsonInteger(ts[0], name, "/tile_stitches/0", 1, 1 << 16));
  tileRows_ = int(jsonInteger(ts[1], name, "/tile_stitches/1", 1, 1 << 16));
  texelX_ = mm[0].get<double>();
  texelY_ = mm[1].get<double>();
  decoder_ = std::make_unique<OnnxModel>(dir / "decoder.onnx", threads);
  if (decoder_->inputSize() != size_t(latent_) + 4 || decoder_->outputSize() != 3)
    throw InputError((dir / "decoder.onnx").string(), "",
                     "expected a decoder from " + std::to_string(latent_ + 4) + " inputs (the code and two directions) to RGB");
  const LatentMatrix codes = readLatents(dir / "latents.npy");
  if (codes.cols != size_t(latent_) || codes.rows != size_t(nx_) * ny_)
    throw InputError((dir / "latents.npy").string(), "",
                     "expected " + std::to_string(nx_ * ny_) + " codes of " + std::to_string(latent_) + " values, got " +
                         std::to_string(codes.rows) + " x " + std::to_string(codes.cols));
  codes_ = codes.values;
}

NeuralBtf::~NeuralBtf() = default;

std::vector<std::array<float, 3>> NeuralBtf::evaluate(const std::vector<Query>& queries) const {
  const size_t in = size_t(latent_) + 4;
  std::vector<float> x(queries.size() * in);
  for (size_t i = 0; i < queries.size(); ++i) {
    const Query& q = queries[i];
    const int t = std::clamp(q.texel, 0, nx_ * ny_ - 1);
    float* row = &x[i * in];
    std::copy_n(&codes_[size_t(t) * latent_], latent_, row);
    row[latent_ + 0] = q.light.x();
    row[latent_ + 1] = q.light.y();
    row[latent_ + 2] = q.view.x();
    row[latent_ + 3] = q.view.y();
  }
  std::vector<float> y(queries.size() * 3);
  if (!queries.empty()) decoder_->run(x.data(), queries.size(), y.data());
  std::vector<std::array<float, 3>> out(queries.size());
  for (size_t i = 0; i < queries.size(); ++i)
    for (int c = 0; c < 3; ++c) out[i][c] = std::max(0.f, std::expm1(y[i * 3 + c]));
  return out;
}

}  // namespace knit
