#include "neural/latents.h"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <regex>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/npy.h"

namespace knit {
namespace {
// The NumPy format (numpy.lib.format, version 1.0-3.0): magic "\x93NUMPY", major, minor, a
// little-endian header length (2 bytes in 1.0, 4 in 2.0 and 3.0), then a Python dict literal
// {'descr': '<f4', 'fortran_order': False, 'shape': (m, n), } and the data.
LatentMatrix readNpy(const std::filesystem::path& file) {
  const std::string f = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(f, "", "cannot open the latent vectors");
  char magic[8];
  if (!in.read(magic, 8) || std::memcmp(magic, "\x93NUMPY", 6) != 0) throw InputError(f, "", "expected a NumPy .npy file");
  const int major = static_cast<unsigned char>(magic[6]);
  uint32_t headerLen = 0;
  unsigned char b[4] = {0, 0, 0, 0};
  if (major == 1) {
    if (!in.read(reinterpret_cast<char*>(b), 2)) throw InputError(f, "", "truncated .npy header");
    headerLen = b[0] | b[1] << 8;
  } else if (major == 2 || major == 3) {
    if (!in.read(reinterpret_cast<char*>(b), 4)) throw InputError(f, "", "truncated .npy header");
    headerLen = b[0] | b[1] << 8 | b[2] << 16 | uint32_t(b[3]) << 24;
  } else {
    throw InputError(f, "", "expected .npy format version 1, 2 or 3, got " + std::to_string(major));
  }
  if (headerLen > (1u << 20)) throw InputError(f, "", "implausible .npy header length");
  std::string header(headerLen, '\0');
  if (!in.read(header.data(), headerLen)) throw InputError(f, "", "truncated .npy header");
  std::smatch d, o, s;
  if (!std::regex_search(header, d, std::regex("'descr':\\s*'([<>|=]?)([fi])(\\d)'")))
    throw InputError(f, "descr", "expected a float32 or float64 array");
  if (std::regex_search(header, o, std::regex("'fortran_order':\\s*True"))) throw InputError(f, "fortran_order", "expected C order");
  if (!std::regex_search(header, s, std::regex("'shape':\\s*\\((\\d+),\\s*(\\d+),?\\s*\\)")))
    throw InputError(f, "shape", "expected a 2-D array of m latent vectors of n values");
  const std::string order = d[1], kind = d[2];
  const int bytes = std::stoi(d[3]);
  if (kind != "f" || (bytes != 4 && bytes != 8)) throw InputError(f, "descr", "expected float32 or float64");
  if (order == ">") throw InputError(f, "descr", "expected little-endian values");
  LatentMatrix m;
  m.rows = std::stoul(s[1]);
  m.cols = std::stoul(s[2]);
  if (m.rows == 0 || m.cols == 0 || m.cols > 4096 || m.rows > (size_t(1) << 26) / m.cols)
    throw InputError(f, "shape", "expected between 1 and 2^26 values with at most 4096 latent dimensions");
  m.values.resize(m.rows * m.cols);
  if (bytes == 4) {
    if (!in.read(reinterpret_cast<char*>(m.values.data()), std::streamsize(m.values.size() * 4)))
      throw InputError(f, "", "fewer values than its shape says");
  } else {
    std::vector<double> v(m.values.size());
    if (!in.read(reinterpret_cast<char*>(v.data()), std::streamsize(v.size() * 8))) throw InputError(f, "", "fewer values than its shape says");
    for (size_t i = 0; i < v.size(); ++i) m.values[i] = float(v[i]);
  }
  return m;
}

LatentMatrix readExr(const std::filesystem::path& file) {
  const std::string f = file.string();
  auto in = OIIO::ImageInput::open(f);
  if (!in) throw InputError(f, "", "expected a readable EXR of latent vectors (one per row)");
  const OIIO::ImageSpec& spec = in->spec();
  LatentMatrix m;
  m.rows = size_t(spec.height);
  m.cols = size_t(spec.width);
  if (m.cols > 4096 || m.rows * m.cols > (size_t(1) << 26)) throw InputError(f, "", "too many values (at most 2^26, 4096 columns)");
  std::vector<float> all(m.rows * m.cols * size_t(spec.nchannels));
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data())) throw InputError(f, "", in->geterror());
  m.values.resize(m.rows * m.cols);
  for (size_t i = 0; i < m.values.size(); ++i) m.values[i] = all[i * size_t(spec.nchannels)];
  return m;
}
}  // namespace

LatentMatrix readLatents(const std::filesystem::path& file) {
  const std::string ext = file.extension().string();
  LatentMatrix m;
  if (ext == ".npy") m = readNpy(file);
  else if (ext == ".exr") m = readExr(file);
  else throw InputError(file.string(), "", "expected latent vectors as .npy or .exr");
  for (size_t i = 0; i < m.values.size(); ++i)
    if (!std::isfinite(m.values[i]))
      throw InputError(file.string(), "row " + std::to_string(i / m.cols) + ", column " + std::to_string(i % m.cols),
                       "expected a finite value");
  return m;
}

void writeNpy(const std::filesystem::path& file, const LatentMatrix& m) {
  AtomicFile out(file);
  {
    std::ofstream os(out.tempPath(), std::ios::binary);
    writeNpyFloat32(os, {m.rows, m.cols}, m.values.data());
    if (!os) throw std::runtime_error(file.string() + ": write failed");
  }
  out.commit();
}

}  // namespace knit
