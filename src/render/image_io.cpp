#include "render/image_io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace knit {

namespace {
void writeImage(const std::filesystem::path& file, const OIIO::ImageSpec& spec, const void* data, OIIO::TypeDesc type,
                const std::string& format) {
  auto out = OIIO::ImageOutput::create(format);
  if (!out) throw std::runtime_error(file.string() + ": no image writer for " + format);
  if (!out->open(file.string(), spec)) throw std::runtime_error(file.string() + ": " + out->geterror());
  if (!out->write_image(type, data)) throw std::runtime_error(file.string() + ": " + out->geterror());
  out->close();
}

float aces(float x) {
  const float a = 2.51f, b = 0.03f, c = 2.43f, d = 0.59f, e = 0.14f;
  return std::clamp((x * (a * x + b)) / (x * (c * x + d) + e), 0.0f, 1.0f);
}
float srgb(float x) { return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1 / 2.4f) - 0.055f; }
}  // namespace

float displayValue(float linear) { return srgb(aces(linear)); }

void writeExr(const std::filesystem::path& file, const Film& film, const std::map<std::string, std::string>& meta) {
  OIIO::ImageSpec spec(film.width, film.height, 3, OIIO::TypeDesc::FLOAT);
  spec.attribute("compression", "zip");
  for (const auto& [k, v] : meta) spec.attribute(k, v);
  writeImage(file, spec, film.pixels.data(), OIIO::TypeDesc::FLOAT, "openexr");
}

std::vector<unsigned char> displayPixels(const Film& film, double exposureEv) {
  std::vector<unsigned char> px(size_t(film.width) * film.height * 3);
  const float scale = float(std::pow(2.0, exposureEv));
  for (size_t i = 0; i < film.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      px[3 * i + c] = (unsigned char)std::lround(255.0f * displayValue(film.pixels[i][c] * scale));
  return px;
}

void writePng(const std::filesystem::path& file, const Film& film, double exposureEv,
              const std::map<std::string, std::string>& meta) {
  std::vector<unsigned char> px = displayPixels(film, exposureEv);
  OIIO::ImageSpec spec(film.width, film.height, 3, OIIO::TypeDesc::UINT8);
  for (const auto& [k, v] : meta) spec.attribute(k, v);
  writeImage(file, spec, px.data(), OIIO::TypeDesc::UINT8, "png");
}

Film readImage(const std::filesystem::path& file) {
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) throw std::runtime_error(file.string() + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<float> data(size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.data()))
    throw std::runtime_error(file.string() + ": " + in->geterror());
  Film f;
  f.width = spec.width;
  f.height = spec.height;
  f.pixels.resize(size_t(f.width) * f.height);
  for (size_t i = 0; i < f.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) f.pixels[i][c] = data[i * spec.nchannels + std::min(c, spec.nchannels - 1)];
  return f;
}

std::string readImageAttribute(const std::filesystem::path& file, const std::string& name) {
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) return "";
  return in->spec().get_string_attribute(name);
}

}  // namespace knit
