#include "inference/yarn_inference.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "analysis/photo_io.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"
#include "inference/yarn_dataset.h"
#include "inference/yarn_labels.h"
#include "neural/onnx_model.h"
#include "scene/fiber_object.h"
#include "render/image_io.h"
#include "render/integrator.h"
#include "scene/scene.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace knit {

namespace {

YarnNetwork readNetwork(const fs::path& file) {
  const std::string f = file.string();
  const json j = parseJson(readTextFile(file, "network description"), f);
  auto need = [&](const json& o, const char* key, const std::string& ptr) -> const json& {
    if (!o.is_object() || !o.contains(key)) throw InputError(f, ptr + "/" + key, "expected the key (written by training/yarn/train.py)");
    return o.at(key);
  };
  YarnNetwork n;
  try {
    n.name = need(j, "name", "").get<std::string>();
    n.kind = need(j, "kind", "").get<std::string>();
    n.file = file.parent_path() / need(j, "file", "").get<std::string>();
    const json& outs = need(j, "outputs", "");
    for (size_t i = 0; i < outs.size(); ++i) {
      const std::string ptr = "/outputs/" + std::to_string(i);
      YarnNetwork::Output o{need(outs[i], "key", ptr).get<std::string>(), need(outs[i], "lo", ptr).get<double>(),
                            need(outs[i], "hi", ptr).get<double>(), need(outs[i], "integer", ptr).get<bool>()};
      if (!findLabel(o.key))
        throw InputError(f, ptr + "/key", "expected a label of the yarn (docs/YARN-INFERENCE.md), not \"" + o.key + "\"");
      n.outputs.push_back(o);
    }
    const json& ply = need(j, "ply_logits", "");
    if (!ply.is_null()) {
      n.plyOffset = need(ply, "offset", "/ply_logits").get<int>();
      n.plyCount = need(ply, "count", "/ply_logits").get<int>();
      n.plyFirst = need(ply, "first", "/ply_logits").get<int>();
    }
    const json& in = need(j, "input", "");
    n.width = need(in, "width", "/input").get<int>();
    n.height = need(in, "height", "/input").get<int>();
    n.mmPerPixel = need(in, "mm_per_pixel", "/input").get<double>();
    const json& size = need(in, "image_size", "/input");
    n.imageWidth = size.at(0).get<int>();
    n.imageHeight = size.at(1).get<int>();
  } catch (const json::exception& e) {
    throw InputError(f, "", std::string("expected a network description of training/yarn/train.py (") + e.what() + ")");
  }
  if (n.width < 8 || n.height < 8 || !(n.mmPerPixel > 0)) throw InputError(f, "/input", "expected a positive input size and scale");
  if (!fs::exists(n.file)) throw InputError(f, "/file", "expected the network " + n.file.string() + " to exist");
  return n;
}

}  // namespace

std::vector<YarnNetwork> loadYarnNetworks(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir.string(), "--models", "expected a directory of exported networks");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".json" && fs::exists(fs::path(e.path()).replace_extension(".onnx"))) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<YarnNetwork> nets;
  for (const auto& f : files) nets.push_back(readNetwork(f));
  if (nets.empty()) throw InputError(dir.string(), "--models", "expected NAME.json + NAME.onnx pairs (training/yarn/train.py)");
  for (const auto& n : nets)
    if (n.width != nets[0].width || n.height != nets[0].height || std::abs(n.mmPerPixel - nets[0].mmPerPixel) > 1e-9)
      throw InputError(n.file.string(), "input",
                       "expected the input of " + nets[0].name + " (" + std::to_string(nets[0].width) + "x" +
                           std::to_string(nets[0].height) + " at " + std::to_string(nets[0].mmPerPixel) + " mm per pixel)");
  return nets;
}

YarnInference inferYarn(const fs::path& photo, const std::vector<YarnNetwork>& networks, const YarnInferenceOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const YarnNetwork& first = networks.at(0);
  // Decoded after its size is checked against the memory budget; the crop and the networks'
  // inputs are small beside it.
  cv::Mat bgr = readPhoto(photo.string(), 8, "reading");
  if (opt.photoMmPerPixel > 0 && std::abs(opt.photoMmPerPixel - first.mmPerPixel) > 1e-12) {
    // To the networks' scale; INTER_AREA averages the pixels a target pixel covers.
    const double f = opt.photoMmPerPixel / first.mmPerPixel;
    cv::resize(bgr, bgr, cv::Size(), f, f, f < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  if (bgr.cols < first.width || bgr.rows < first.height) {
    char msg[256];
    std::snprintf(msg, sizeof msg, "expected at least %dx%d pixels at %.4g mm per pixel (the networks' crop), got %dx%d%s",
                  first.width, first.height, first.mmPerPixel, bgr.cols, bgr.rows,
                  opt.photoMmPerPixel > 0 ? " after scaling" : "; give --mm-per-pixel for a photo at another scale");
    throw InputError(photo.string(), "", msg);
  }
  YarnInference r;
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  r.width = rgb.cols;
  r.height = rgb.rows;
  r.rgb.assign(rgb.data, rgb.data + size_t(rgb.cols) * rgb.rows * 3);
  // The centered crop of training/yarn/yarnnet.py (offsets rounded down), planar CHW floats.
  const int W = first.width, H = first.height, x0 = (rgb.cols - W) / 2, y0 = (rgb.rows - H) / 2;
  std::vector<float> input(size_t(3) * W * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const unsigned char* p = rgb.ptr<unsigned char>(y0 + y) + 3 * (x0 + x);
      for (int c = 0; c < 3; ++c) input[(size_t(c) * H + y) * W + x] = float(p[c]) * (2.0f / 255.0f) - 1.0f;
    }

  auto apply = [&](const YarnNetwork& n) {
    OnnxModel model(n.file, opt.threads);
    const size_t outs = n.outputs.size() + size_t(n.plyOffset >= 0 ? n.plyCount : 0);
    if (model.inputSize() != input.size())
      throw InputError(n.file.string(), "input", "expected " + std::to_string(input.size()) + " values (3x" + std::to_string(H) + "x" +
                                                     std::to_string(W) + " as " + n.name + ".json says), the network takes " +
                                                     std::to_string(model.inputSize()));
    if (model.outputSize() != outs)
      throw InputError(n.file.string(), "output", "expected " + std::to_string(outs) + " values as " + n.name +
                                                      ".json says, the network gives " + std::to_string(model.outputSize()));
    std::vector<float> out(outs);
    model.run(input.data(), 1, out.data());
    r.outputs[n.name] = out;
    return out;
  };
  auto setLabel = [&](const YarnNetwork::Output& o, float v, const std::string& source) {
    findLabel(o.key)->set(r.yarn, denormalizeLabel(o.lo, o.hi, v));
    r.source[o.key] = source;
  };

  for (const auto& l : yarnLabels()) r.source[l.key] = "default";
  r.source["ply_count"] = "default";
  const auto raw = std::find_if(networks.begin(), networks.end(), [&](const YarnNetwork& n) { return n.name == opt.raw; });
  if (raw == networks.end()) throw InputError(opt.raw, "--raw", "expected a network of the models directory (e.g. reg)");
  // The raw network, then the flyaway network, then the per-parameter networks over the raw
  // network's values (Table 5.2: they are the more accurate).
  std::vector<const YarnNetwork*> order = {&*raw};
  for (const YarnNetwork& n : networks)
    if (n.kind == "flyaway") order.push_back(&n);
  if (opt.perParameter)
    for (const YarnNetwork& n : networks)
      if (n.kind == "param") order.push_back(&n);
  for (const YarnNetwork* n : order) {
    const std::vector<float> out = apply(*n);
    for (size_t i = 0; i < n->outputs.size(); ++i) setLabel(n->outputs[i], out[i], n->name);
    if (n->plyOffset >= 0) {
      const auto b = out.begin() + n->plyOffset;
      r.yarn.plyCount = n->plyFirst + int(std::max_element(b, b + n->plyCount) - b);
      r.source["ply_count"] = n->name;
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void writeSideBySide(const fs::path& png, const YarnInference& inf, const YarnNetwork& net, int spp,
                     const std::array<double, 3>& albedo, double roughness, int threads, const ProgressFn& progress) {
  PhotoConditions c;
  c.albedo = albedo;
  c.roughness = roughness;
  const json sceneJson = yarnPhotoScene(inf.yarn, c, net.imageWidth, net.imageHeight, spp, 1);
  const Scene scene = parseScene(sceneJson.dump(), png.string() + " (the inferred yarn's scene)");
  const FiberVolume volume = buildFiberVolume(scene, progress);
  RenderOptions ro;
  ro.threads = threads;
  ro.progress = progress;
  const Film film = renderScene(scene.renderSpec(), volume, ro);
  AtomicFile out(png);
  std::vector<unsigned char> renderRgb = displayPixels(film, scene.film.exposureEv);
  cv::Mat render;
  cv::cvtColor(cv::Mat(film.height, film.width, CV_8UC3, renderRgb.data()), render, cv::COLOR_RGB2BGR);
  out.write([&](const fs::path& temp) {
    cv::Mat photoRgb(inf.height, inf.width, CV_8UC3, const_cast<unsigned char*>(inf.rgb.data())), photo;
    cv::cvtColor(photoRgb, photo, cv::COLOR_RGB2BGR);
    if (photo.cols != render.cols)
      cv::resize(photo, photo, cv::Size(render.cols, int(std::lround(double(photo.rows) * render.cols / photo.cols))), 0, 0,
                 cv::INTER_AREA);
    const int gap = 4;
    cv::Mat sheet(photo.rows + render.rows + gap, render.cols, CV_8UC3, cv::Scalar(255, 255, 255));
    photo.copyTo(sheet(cv::Rect(0, 0, photo.cols, photo.rows)));
    render.copyTo(sheet(cv::Rect(0, photo.rows + gap, render.cols, render.rows)));
    const double fs = std::max(0.35, render.rows / 300.0);
    auto label = [&](const std::string& text, int y) {
      cv::putText(sheet, text, cv::Point(6, y), cv::FONT_HERSHEY_SIMPLEX, fs, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
      cv::putText(sheet, text, cv::Point(6, y), cv::FONT_HERSHEY_SIMPLEX, fs, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    };
    label("photo", int(18 * fs / 0.5));
    label("inferred yarn", photo.rows + gap + int(18 * fs / 0.5));
    if (!cv::imwrite(temp.string(), sheet)) throw std::runtime_error(png.string() + ": cannot write the side-by-side image");
  });
  out.commit();
}

}  // namespace knit
