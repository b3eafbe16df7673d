// knitlatent shapley DECODER.onnx LATENTS.npy|.exr [--method exact|permutation|stratified]
//            [--contribution absolute|signed [--per-example PHI.npy]] -o VALUES.json
// Orders the latent dimensions of an encoder-decoder by their Shapley values with the decoder
// as the coalition function (Trunz et al. 2022, Sec. 3.3-3.4), run through the ONNX Runtime C
// API in large batches: values, standard errors, the order, the cumulative contribution, the k
// that covers a share of it, and a chart of the cumulative contribution.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/core.hpp>

#include "cli_main.h"
#include "core/atomic_file.h"
#include "core/json_object.h"
#include "core/text_file.h"
#include "core/error.h"
#include "core/output_paths.h"
#include "core/random.h"
#include "evaluation/chart.h"
#include "neural/latents.h"
#include "neural/onnx_model.h"
#include "neural/shapley.h"
#include "progress_bar.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace knit;

namespace {
void writeCumulativeChart(const fs::path& file, const ShapleyResult& r, double coverage, size_t k, const std::string& title) {
  ChartSeries cum{"cumulative contribution", {}, {}, true};
  for (size_t i = 0; i < r.cumulative.size(); ++i) cum.points.emplace_back(double(i + 1), r.cumulative[i]);
  char label[64];
  std::snprintf(label, sizeof label, "k = %zu covers %.0f%%", k, 100 * coverage);
  ChartSeries chosen{label, {cv::Point2d(double(k), r.cumulative[k - 1])}, {label}, false};
  ChartSpec spec;
  spec.title = title;
  spec.xLabel = "latent dimensions kept (in the Shapley order)";
  spec.yLabel = "share of the total contribution";
  spec.yMin = 0;
  spec.yMax = 1.05;
  spec.hLines = {coverage};
  writeChart(file, spec, {cum, chosen});
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"knitlatent: Shapley values of the latent dimensions of an encoder-decoder"};
  app.require_subcommand(1);
  auto* sh = app.add_subcommand("shapley", "order a decoder's latent dimensions by their Shapley values");
  std::string decoderPath, latentPath, outPath, chartPath, methodName = "permutation", normName = "l1";
  std::string contributionName = "absolute", perExamplePath;
  size_t samples = 0;
  uint64_t seed = 1, budget = 0;
  double error = 0.01, coverage = 0.95;
  int threads = 0, layers = -1;
  size_t batch = 4096;
  bool quiet = false;
  sh->add_option("decoder", decoderPath, "the decoder as ONNX: input [batch, n] latent values, any float output")->required();
  sh->add_option("latents", latentPath, "example latent vectors, m x n (.npy float32/float64, or an EXR with one vector per row)")
      ->required();
  sh->add_option("--method", methodName,
                 "exact (2^n coalitions, n <= 20), permutation (antithetic pairs), stratified (by coalition size, Neyman "
                 "allocation) or layered (the outer coalition sizes enumerated, the others in balanced blocks of orders)")
      ->capture_default_str();
  sh->add_option("--norm", normName, "the output's change as l1 (sum of absolute values, the seed's) or l2")->capture_default_str();
  sh->add_option("--contribution", contributionName,
                 "absolute (|d(z_S+i) - d(z_S)| inside the sum over coalitions, the seed's Eq. 2) or signed (the textbook "
                 "Shapley value per latent vector and output, as SHAP explainers estimate it; its norm over the outputs, "
                 "averaged over the latent vectors)")
      ->capture_default_str();
  sh->add_option("--per-example", perExamplePath,
                 "signed: write phi_ic(z) as .npy of shape (m * n, outputs), row z * n + i (m latent vectors in the order used)");
  sh->add_option("--layers", layers,
                 "layered: coalition sizes enumerated from each end (default: the most whose coalitions cost at most half "
                 "the --budget per latent vector, or one block without a budget)")
      ->check(CLI::Range(0, 31));
  sh->add_option("--samples", samples, "use this many of the latent vectors, drawn with --seed (default: all)")->check(CLI::PositiveNumber);
  sh->add_option("--seed", seed, "seed of the sampling")->capture_default_str();
  sh->add_option("--error", error, "stop when every standard error is at most this share of the largest value")
      ->capture_default_str()->check(CLI::Range(1e-6, 1.0));
  sh->add_option("--budget", budget, "stop after this many decoder evaluations (0: no limit)")->capture_default_str();
  sh->add_option("--coverage", coverage, "share of the total contribution the chosen k covers")->capture_default_str()
      ->check(CLI::Range(0.01, 1.0));
  sh->add_option("--batch", batch, "latent vectors per decoder call")->capture_default_str()->check(CLI::Range(1, 1 << 20));
  sh->add_option("--threads", threads, "ONNX Runtime threads (default: its own choice)")->check(CLI::Range(1, 1024));
  sh->add_option("-o,--output", outPath, "values as JSON")->required();
  sh->add_option("--chart", chartPath, "chart of the cumulative contribution (default: the output with .png)");
  std::string referencePath;
  sh->add_option("--reference", referencePath, "values of the same decoder and latents (e.g. --method exact) to measure the error against");
  sh->add_flag("-q,--quiet", quiet, "no progress output");
  addMemoryBudgetOption(*sh);
  if (auto code = parseCommandLine(app, argc, argv)) return *code;

  ProgressBar::installInterruptHandler();
  ProgressBar bar(quiet);
  return runReportingErrors("knitlatent", [&]() -> int {
    ShapleyOptions opt;
    if (methodName == "exact") opt.method = ShapleyMethod::Exact;
    else if (methodName == "permutation") opt.method = ShapleyMethod::Permutation;
    else if (methodName == "stratified") opt.method = ShapleyMethod::Stratified;
    else if (methodName == "layered") opt.method = ShapleyMethod::Layered;
    else throw InputError("--method", methodName, "expected exact, permutation, stratified or layered");
    opt.layers = layers;
    if (normName == "l1") opt.norm = OutputNorm::L1;
    else if (normName == "l2") opt.norm = OutputNorm::L2;
    else throw InputError("--norm", normName, "expected l1 or l2");
    if (contributionName == "absolute") opt.contribution = Contribution::Absolute;
    else if (contributionName == "signed") opt.contribution = Contribution::Signed;
    else throw InputError("--contribution", contributionName, "expected absolute or signed");
    if (!perExamplePath.empty() && opt.contribution != Contribution::Signed)
      throw InputError("--per-example", perExamplePath, "per-example values are the signed contribution's: add --contribution signed");
    if (opt.contribution == Contribution::Signed && opt.method == ShapleyMethod::Stratified)
      throw InputError("--method", methodName, "signed contributions are computed by exact or permutation");
    opt.keepPerExample = !perExamplePath.empty();
    if (chartPath.empty()) chartPath = fs::path(outPath).replace_extension(".png").string();
    checkOutputExtension({"-o", outPath}, {".json"});
    checkOutputExtension({"--chart", chartPath}, {".png"});
    if (!perExamplePath.empty()) checkOutputExtension({"--per-example", perExamplePath}, {".npy"});
    checkOutputs({{"the decoder", decoderPath}, {"the latent vectors", latentPath}, {"the reference values", referencePath}},
                 {{"-o", outPath}, {"--chart", chartPath}, {"--per-example", perExamplePath}});

    OnnxModel model(decoderPath, threads);
    LatentMatrix z = readLatents(latentPath);
    if (model.inputShape().size() != 2 || size_t(model.inputShape()[1]) != z.cols)
      throw InputError(decoderPath, "input", "expected [batch, " + std::to_string(z.cols) + "] for the " + std::to_string(z.cols) +
                                                 " columns of " + latentPath);
    // The m example latents: all, or a seeded sample of them.
    std::vector<float> latents;
    size_t m = z.rows;
    if (samples > 0 && samples < z.rows) {
      std::vector<size_t> rows(z.rows);
      std::iota(rows.begin(), rows.end(), 0);
      Rng rng(seed, 0x4c41);
      for (size_t a = 0; a < samples; ++a) std::swap(rows[a], rows[a + size_t(rng.uniformInt(0, int(z.rows - 1 - a)))]);
      for (size_t a = 0; a < samples; ++a) latents.insert(latents.end(), z.row(rows[a]), z.row(rows[a]) + z.cols);
      m = samples;
    } else {
      latents = z.values;
    }
    // The reference is checked before the work.
    json ref;
    if (!referencePath.empty()) {
      ref = parseJson(readTextFile(referencePath, "reference values"), referencePath);
      if (!ref.contains("values") || !ref["values"].is_array() || ref["values"].size() != z.cols ||
          !std::all_of(ref["values"].begin(), ref["values"].end(), [](const json& v) { return v.is_number(); }))
        throw InputError(referencePath, "/values", "expected " + std::to_string(z.cols) + " values, one per latent dimension");
    }
    BatchDecoder dec{z.cols, model.outputSize(), [&](const float* in, size_t count, float* out) { model.run(in, count, out); }};
    // The decoder's input and output of one batch, and the per-example values, against the
    // memory budget before any evaluation.
    const double batchBytes = 2 * 4.0 * double(batch) * double(z.cols + model.outputSize());
    checkMemory(decoderPath, "--batch", batchBytes,
                "a batch of " + std::to_string(batch) + " latent vectors with " + std::to_string(model.outputSize()) + " outputs each");
    if (!perExamplePath.empty())
      checkMemory(latentPath, "--per-example", batchBytes + 4.0 * double(m) * double(z.cols) * double(model.outputSize()),
                  "phi of " + std::to_string(m) + " x " + std::to_string(z.cols) + " x " + std::to_string(model.outputSize()) + " values");
    opt.seed = seed;
    opt.relativeError = error;
    opt.maxEvaluations = budget;
    opt.batch = batch;
    opt.progress = [&](const std::string& stage, double f) { return bar.update(stage, f); };
    ShapleyResult r;
    try {
      r = shapleyValues(dec, latents, m, opt);
    } catch (const std::invalid_argument& e) {
      throw InputError(decoderPath, "--method " + methodName, e.what());
    }
    bar.finish();

    const size_t k = dimensionsCovering(r, coverage);
    json out = {{"decoder", fs::path(decoderPath).filename().string()},
                {"latents", fs::path(latentPath).filename().string()},
                {"n", z.cols},
                {"m", m},
                {"outputs", model.outputSize()},
                {"method", methodName},
                {"norm", normName},
                {"contribution", contributionName},
                {"seed", seed},
                {"values", r.values},
                {"standard_errors", r.standardErrors},
                {"order", r.order},
                {"cumulative", r.cumulative},
                {"coverage", coverage},
                {"k", k},
                {"evaluations", r.evaluations},
                {"seconds", r.seconds},
                {"converged", r.converged},
                {"layers", opt.method == ShapleyMethod::Layered ? json(r.layers) : json(nullptr)},
                {"relative_error_target", error},
                {"onnxruntime", OnnxModel::runtimeVersion()}};
    if (!referencePath.empty()) {
      // Errors against the reference, relative to its largest value; and how many values lie
      // within 2 of their standard errors of it (about 95 % if the errors are honest).
      const auto rv = ref["values"].get<std::vector<double>>();
      const double top = *std::max_element(rv.begin(), rv.end());
      double maxErr = 0, sq = 0;
      size_t within = 0;
      for (size_t i = 0; i < rv.size(); ++i) {
        const double e = std::fabs(r.values[i] - rv[i]);
        maxErr = std::max(maxErr, e);
        sq += e * e;
        within += e <= 2 * r.standardErrors[i];
      }
      out["reference"] = {{"file", fs::path(referencePath).filename().string()},
                          {"max_error_relative", maxErr / top},
                          {"rms_error_relative", std::sqrt(sq / double(rv.size())) / top},
                          {"within_2_standard_errors", double(within) / double(rv.size())},
                          {"same_order", ref.contains("order") && ref["order"].is_array() && ref["order"] == json(r.order)}};
    }
    if (ProgressBar::interrupted()) throw Cancelled{};
    writeCumulativeChart(chartPath, r, coverage, k,
                         fs::path(decoderPath).filename().string() + ": " + methodName + " Shapley values, n = " +
                             std::to_string(z.cols) + ", m = " + std::to_string(m));
    if (!perExamplePath.empty()) writeNpy(perExamplePath, LatentMatrix{m * z.cols, model.outputSize(), std::move(r.perExample)});
    writeFileAtomically(outPath, out.dump(1) + "\n");
    if (!quiet) {
      const double worst = r.standardErrors.empty() ? 0 : *std::max_element(r.standardErrors.begin(), r.standardErrors.end());
      std::fprintf(stderr, "knitlatent: n = %zu, m = %zu, %s: %llu decoder evaluations in %.2f s, largest standard error %.3g%s\n"
                           "  order:", z.cols, m, methodName.c_str(), (unsigned long long)r.evaluations, r.seconds, worst,
                   r.converged ? "" : " (stopped by --budget before --error was met)");
      for (int d : r.order) std::fprintf(stderr, " %d", d);
      std::fprintf(stderr, "\n  k = %zu dimensions cover %.0f%%; wrote %s and %s\n", k, 100 * coverage, outPath.c_str(), chartPath.c_str());
    }
    return 0;
  }, [&] { bar.finish(); });
}
