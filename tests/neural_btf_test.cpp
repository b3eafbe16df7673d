// The neural BTF as knitrender reads it (src/neural/neural_btf.h), on the models that the
// latent_algorithm1_btf test exports from knitrender's CI capture: the C++ side, through ONNX
// Runtime, gives PyTorch's values for the same queries; a folder that is not a model is bad
// input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "neural/neural_btf.h"

using namespace knit;
namespace fs = std::filesystem;

/// The model's values for the queries of its check.json, against those PyTorch gave.
void expectPyTorchsValues(const fs::path& dir) {
  {
    const auto& e = fs::directory_entry(dir);
    const NeuralBtf btf(e.path(), 1);
    const nlohmann::json check = nlohmann::json::parse(std::ifstream(e.path() / "check.json"));
    std::vector<NeuralBtf::Query> q;
    for (const auto& c : check) {
      NeuralBtf::Query x;
      x.texel = c["texel"];
      for (int i = 0; i < 3; ++i) {
        x.light[i] = c["light"][i];
        x.view[i] = c["view"][i];
      }
      q.push_back(x);
    }
    const auto out = btf.evaluate(q);
    ASSERT_EQ(out.size(), check.size());
    for (size_t i = 0; i < out.size(); ++i)
      for (int c = 0; c < 3; ++c) {
        const double want = check[i]["rgb"][c];
        EXPECT_NEAR(out[i][c], want, 1e-5 + 1e-4 * want) << e.path() << " query " << i;
      }
  }
}

TEST(NeuralBtf, GivesPyTorchsValuesForTheSameQueries) {
  int models = 0;
  for (const auto& e : fs::directory_iterator(NEURAL_BTF_RUN)) {
    if (e.path().filename().string().rfind("model_k", 0) != 0) continue;
    expectPyTorchsValues(e.path());
    ++models;
  }
  EXPECT_GE(models, 2) << "the full model and at least one pruned one";
}

TEST(NeuralBtf, CommittedModelsGivePyTorchsValues) {
  int models = 0;
  for (const auto& e : fs::directory_iterator(MODELS_BTF_DIR)) {
    expectPyTorchsValues(e.path());
    ++models;
  }
  EXPECT_GE(models, 1);
}

TEST(NeuralBtf, AFolderThatIsNotAModelIsBadInput) {
  const fs::path dir = fs::temp_directory_path() / ("knit_neural_btf_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EXPECT_THROW(NeuralBtf{dir}, InputError);
  std::ofstream(dir / "btf.json") << R"({"format": "knit-neural-btf-1", "latent": 8, "texels": [4, 3], "texel_mm": [0.2, 0.2]})";
  EXPECT_THROW(NeuralBtf{dir}, InputError);  // no decoder.onnx
  std::ofstream(dir / "btf.json") << R"({"format": "something else"})";
  try {
    NeuralBtf{dir};
    ADD_FAILURE() << "accepted another format";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/format"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}
