// Film output through OpenImageIO: float EXR with metadata, tone-mapped 8-bit PNG.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "render/integrator.h"

namespace knit {

/// Writes linear RGB as a 32-bit float EXR; each metadata entry becomes a string attribute
/// (e.g. "knit:spp").
void writeExr(const std::filesystem::path& file, const Film& film, const std::map<std::string, std::string>& meta);

/// A linear value as the PNG shows it, in [0, 1]: the ACES filmic curve (Narkowicz 2015), then
/// sRGB encoding.
float displayValue(float linear);

/// The film as the PNG shows it: 8-bit RGB, row-major, after exposure (stops) and displayValue.
std::vector<unsigned char> displayPixels(const Film& film, double exposureEv);

/// Writes an sRGB PNG: exposure (stops), the ACES filmic curve (Narkowicz 2015), sRGB encoding.
/// Each metadata entry becomes a tEXt chunk (e.g. "knit:scene_hash").
void writePng(const std::filesystem::path& file, const Film& film, double exposureEv,
              const std::map<std::string, std::string>& meta = {});

/// Reads an RGB(A) image (EXR, PNG, ...) as linear floats for EXR, raw values otherwise.
Film readImage(const std::filesystem::path& file);

/// A metadata attribute of an image file ("" if absent).
std::string readImageAttribute(const std::filesystem::path& file, const std::string& name);

}  // namespace knit
