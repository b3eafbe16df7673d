#include "farm/image_meta.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <vector>

namespace knit::farm {
namespace {
bool readBytes(std::ifstream& in, void* out, size_t n) { return bool(in.read(static_cast<char*>(out), std::streamsize(n))); }

std::string readCString(std::ifstream& in, size_t maxLength) {
  std::string s;
  for (char c; in.get(c) && c != '\0';) {
    if (s.size() >= maxLength) return {};
    s += c;
  }
  return s;
}

// OpenEXR: magic 76 2f 31 01, a 4-byte version field, then the header: attributes of
// (name \0, type name \0, int32 little-endian size, value) up to an empty name.
std::string exrAttribute(std::ifstream& in, const std::string& name) {
  unsigned char head[8];
  if (!readBytes(in, head, 8) || std::memcmp(head, "\x76\x2f\x31\x01", 4) != 0) return {};
  const bool longNames = head[5] & 0x04;  // version flag bit 10
  const size_t maxName = longNames ? 255 : 31;
  for (int attributes = 0; attributes < 10000; ++attributes) {
    const std::string attr = readCString(in, maxName);
    if (attr.empty()) return {};  // end of the header (or damage)
    const std::string type = readCString(in, maxName);
    unsigned char sz[4];
    if (type.empty() || !readBytes(in, sz, 4)) return {};
    const uint32_t size = uint32_t(sz[0]) | uint32_t(sz[1]) << 8 | uint32_t(sz[2]) << 16 | uint32_t(sz[3]) << 24;
    if (size > (1u << 26)) return {};
    if (attr == name && type == "string") {
      std::string value(size, '\0');
      return readBytes(in, value.data(), size) ? value : std::string();
    }
    in.seekg(size, std::ios::cur);
    if (!in) return {};
  }
  return {};
}

// PNG: the 8-byte signature, then chunks of (uint32 big-endian length, type, data, CRC);
// a tEXt chunk's data is keyword \0 text.
std::string pngText(std::ifstream& in, const std::string& name) {
  unsigned char sig[8];
  if (!readBytes(in, sig, 8) || std::memcmp(sig, "\x89PNG\r\n\x1a\n", 8) != 0) return {};
  for (int chunks = 0; chunks < 100000; ++chunks) {
    unsigned char h[8];
    if (!readBytes(in, h, 8)) return {};
    const uint32_t length = uint32_t(h[0]) << 24 | uint32_t(h[1]) << 16 | uint32_t(h[2]) << 8 | uint32_t(h[3]);
    const std::string type(reinterpret_cast<char*>(h + 4), 4);
    if (type == "IEND" || length > (1u << 31) - 1) return {};
    if (type == "tEXt" && length <= (1u << 20)) {
      std::vector<char> data(length);
      if (!readBytes(in, data.data(), length)) return {};
      const auto zero = std::find(data.begin(), data.end(), '\0');
      if (zero != data.end() && std::string(data.begin(), zero) == name) return std::string(zero + 1, data.end());
      in.seekg(4, std::ios::cur);  // CRC
    } else {
      in.seekg(std::streamoff(length) + 4, std::ios::cur);
    }
    if (!in) return {};
  }
  return {};
}
}  // namespace

std::string imageStringAttribute(const std::filesystem::path& file, const std::string& name) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return {};
  const std::string ext = file.extension().string();
  if (ext == ".exr") return exrAttribute(in, name);
  if (ext == ".png") return pngText(in, name);
  return {};
}

}  // namespace knit::farm
