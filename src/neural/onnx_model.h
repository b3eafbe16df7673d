// A network exported to ONNX, run through the ONNX Runtime C API (the header stays in
// onnx_model.cpp): one float input and one float output whose first dimension is the batch.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace knit {

class OnnxModel {
 public:
  /// Loads the model; `threads` is ONNX Runtime's intra-op thread count (0: its default).
  /// Throws knit::InputError naming the file when it cannot be read, is not ONNX, or has not
  /// exactly one float input and one float output.
  explicit OnnxModel(const std::filesystem::path& file, int threads = 0);
  ~OnnxModel();
  OnnxModel(const OnnxModel&) = delete;
  OnnxModel& operator=(const OnnxModel&) = delete;

  /// Shapes as the model declares them; -1 for a dynamic dimension (the batch, usually).
  const std::vector<int64_t>& inputShape() const;
  const std::vector<int64_t>& outputShape() const;
  /// Values per sample (the product of the dimensions after the first).
  size_t inputSize() const;
  size_t outputSize() const;
  /// The batch size the model requires, 0 when it takes any.
  int64_t fixedBatch() const;

  /// Runs `count` samples: `in` holds count x inputSize() floats, `out` receives
  /// count x outputSize(). A model with a fixed batch is run in chunks of it (the last one
  /// padded with zeros).
  void run(const float* in, size_t count, float* out);

  /// "1.32.0": the ONNX Runtime library in use.
  static std::string runtimeVersion();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace knit
