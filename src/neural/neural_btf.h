// A neural BTF (Rainer et al. 2019) as training/latent/neuralbtf.py exports it: a decoder run
// through the ONNX Runtime C API that maps a texel's latent code with a light and a view
// direction to RGB, and the codes of the tile's texels. The model folder holds decoder.onnx,
// latents.npy (one code per texel, row-major from the tile's top row) and btf.json.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <memory>
#include <vector>

namespace knit {

class OnnxModel;

class NeuralBtf {
 public:
  /// Reads the model folder. Throws knit::InputError naming the file and what was expected
  /// (a missing file, another format, codes that do not match the decoder or the texels).
  explicit NeuralBtf(const std::filesystem::path& dir, int threads = 0);
  ~NeuralBtf();
  NeuralBtf(const NeuralBtf&) = delete;
  NeuralBtf& operator=(const NeuralBtf&) = delete;

  int latent() const { return latent_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double texelX() const { return texelX_; }  ///< mm
  double texelY() const { return texelY_; }
  int tileCols() const { return tileCols_; }  ///< stitches across and up the tile (one pattern repeat)
  int tileRows() const { return tileRows_; }

  struct Query {
    int texel = 0;                ///< row * nx + column, row 0 at the tile's top
    Eigen::Vector3f light, view;  ///< unit, toward the light and the viewer
  };
  /// The BTF value L_o / E of each query (expm1 of the decoder's log-domain output, at least
  /// 0), decoded in one batch.
  std::vector<std::array<float, 3>> evaluate(const std::vector<Query>& queries) const;

 private:
  std::unique_ptr<OnnxModel> decoder_;
  std::vector<float> codes_;  ///< texels x latent
  int latent_ = 0, nx_ = 0, ny_ = 0, tileCols_ = 1, tileRows_ = 1;
  double texelX_ = 0, texelY_ = 0;
};

}  // namespace knit
