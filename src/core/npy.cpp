#include "core/npy.h"

#include <cstdint>
#include <string>

namespace knit {

void writeNpyFloat32(std::ostream& os, const std::vector<size_t>& shape, const float* data) {
  std::string dims;
  size_t count = 1;
  for (size_t i = 0; i < shape.size(); ++i) {
    dims += (i ? ", " : "") + std::to_string(shape[i]);
    count *= shape[i];
  }
  if (shape.size() == 1) dims += ",";  // a 1-tuple
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  // Pad with spaces so that magic + length + header + '\n' is a multiple of 64 bytes.
  while ((10 + header.size() + 1) % 64) header += ' ';
  header += '\n';
  os.write("\x93NUMPY\x01\x00", 8);
  const uint16_t len = uint16_t(header.size());
  const char lenBytes[2] = {char(len & 0xff), char(len >> 8)};
  os.write(lenBytes, 2);
  os << header;
  os.write(reinterpret_cast<const char*>(data), std::streamsize(count * sizeof(float)));
}

}  // namespace knit
