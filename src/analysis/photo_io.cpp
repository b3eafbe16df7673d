#include "analysis/photo_io.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <opencv2/core.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <system_error>

#include "core/budget.h"
#include "core/error.h"

namespace knit {
namespace {

/// libpng (under OpenImageIO) prints "libpng error: ..." on stderr before its error comes
/// back; while a photo is decoded, the process's stderr goes to /dev/null so that the one line
/// a tool prints is its own.
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null >= 0) ::dup2(null, 2);
    if (null >= 0) ::close(null);
  }
  ~QuietStderr() {
    std::fflush(stderr);
    if (saved_ >= 0) {
      ::dup2(saved_, 2);
      ::close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

/// The format a photo's first bytes announce, as OpenImageIO names its readers; "" for none
/// of the photo formats. Only these readers are tried: OpenImageIO left to guess tries every
/// plugin it has (RAW, DICOM, FITS, video, ...), some for seconds on a few hundred bytes.
std::string sniffFormat(const unsigned char* b, size_t n) {
  auto starts = [&](const char* magic, size_t len) { return n >= len && std::memcmp(b, magic, len) == 0; };
  if (starts("\x89PNG\r\n\x1a\n", 8)) return "png";
  if (starts("\xff\xd8\xff", 3)) return "jpeg";
  if (starts("II*\0", 4) || starts("MM\0*", 4) || starts("II+\0", 4) || starts("MM\0+", 4)) return "tiff";
  if (starts("BM", 2)) return "bmp";
  if (n >= 12 && starts("RIFF", 4) && std::memcmp(b + 8, "WEBP", 4) == 0) return "webp";
  if (n >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' && std::isspace(b[2])) return "pnm";
  if (starts("v/1\x01", 4)) return "openexr";
  if (starts("#?RADIANCE", 10) || starts("#?RGBE", 6)) return "hdr";
  return "";
}

const char* const kPhotoFormats = "a PNG, JPEG, TIFF, BMP, WebP, PNM, OpenEXR or Radiance HDR photo";

/// One line of OpenImageIO's error text (it may hold several), for messages.
std::string firstLine(std::string s) {
  const size_t nl = s.find('\n');
  if (nl != std::string::npos) s.resize(nl);
  return s.empty() ? std::string("unreadable") : s;
}

/// Orientation values of the EXIF/TIFF tag (1 = as stored) applied to `img`.
cv::Mat orient(const cv::Mat& img, int orientation) {
  cv::Mat out;
  switch (orientation) {
    case 2: cv::flip(img, out, 1); return out;
    case 3: cv::flip(img, out, -1); return out;
    case 4: cv::flip(img, out, 0); return out;
    case 5: cv::transpose(img, out); return out;
    case 6: cv::transpose(img, out); cv::flip(out, out, 1); return out;
    case 7: cv::transpose(img, out); cv::flip(out, out, -1); return out;
    case 8: cv::transpose(img, out); cv::flip(out, out, 0); return out;
    default: return img;
  }
}

/// `open` returns the opened reader or nothing, leaving its reason in `openError`.
cv::Mat decode(const std::function<std::unique_ptr<OIIO::ImageInput>()>& open, const std::string& openError, const std::string& name,
               double bytesPerPixel, const std::string& use) {
  std::unique_ptr<OIIO::ImageInput> in;
  {
    QuietStderr quiet;
    in = open();
  }
  if (!in) {
    const std::string why = openError.empty() ? OIIO::geterror() : openError;
    throw InputError(name, "", "a readable image (PNG, JPEG, TIFF, ...); " + firstLine(why));
  }
  const OIIO::ImageSpec spec = in->spec();
  const int w = spec.width, h = spec.height, nc = spec.nchannels;
  if (w <= 0 || h <= 0 || nc <= 0 || spec.depth != 1)
    throw InputError(name, "", "a 2D image with at least one channel, got " + std::to_string(w) + " x " + std::to_string(h) +
                                   " pixels of " + std::to_string(nc) + " channels");
  const double pixels = double(w) * double(h);
  // Read in its own format (the reader's buffer, converted from), decoded at 8 bits with all
  // its channels, then as BGR, then what the caller spends.
  checkMemory(name, "", pixels * (double(nc) * double(spec.format.size()) + double(nc) + 3 + 3 + bytesPerPixel),
              use + " a " + std::to_string(w) + " x " + std::to_string(h) + " photo");
  if (pixels > double(1 << 30)) throw InputError(name, "", "at most 2^30 pixels, got " + std::to_string(w) + " x " + std::to_string(h));
  cv::Mat raw(h, w, CV_8UC(std::min(nc, 4)));
  std::vector<unsigned char> all;
  QuietStderr quiet;
  const bool ok = nc <= 4 ? in->read_image(0, 0, 0, nc, OIIO::TypeDesc::UINT8, raw.data)
                          : (all.resize(size_t(pixels) * nc), in->read_image(0, 0, 0, nc, OIIO::TypeDesc::UINT8, all.data()));
  if (!ok) throw InputError(name, "", "a readable image; it is damaged: " + firstLine(in->geterror()));
  if (nc > 4)  // keep the first three channels
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 4; ++c) raw.ptr<unsigned char>(y)[x * 4 + c] = all[(size_t(y) * w + x) * nc + c];
  cv::Mat bgr(h, w, CV_8UC3);
  const int ch = raw.channels();
  for (int y = 0; y < h; ++y) {
    const unsigned char* s = raw.ptr<unsigned char>(y);
    unsigned char* d = bgr.ptr<unsigned char>(y);
    for (int x = 0; x < w; ++x, s += ch, d += 3) {
      if (ch < 3) d[0] = d[1] = d[2] = s[0];  // grey (and alpha)
      else d[0] = s[2], d[1] = s[1], d[2] = s[0];
    }
  }
  return orient(bgr, spec.get_int_attribute("Orientation", 1));
}

}  // namespace

cv::Mat readPhoto(const std::string& file, double bytesPerPixel, const std::string& use) {
  std::error_code ec;
  const auto st = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::exists(st)) throw InputError(file, "", "the photo does not exist");
  if (!std::filesystem::is_regular_file(st)) throw InputError(file, "", "a regular file (not a directory, FIFO or device)");
  const auto size = std::filesystem::file_size(file, ec);
  if (ec || size > kMaxPhotoFileBytes) throw InputError(file, "", "a photo of at most 1 GiB");
  unsigned char head[16] = {};
  size_t n = 0;
  if (FILE* f = std::fopen(file.c_str(), "rb")) {
    n = std::fread(head, 1, sizeof head, f);
    std::fclose(f);
  }
  const std::string format = sniffFormat(head, n);
  std::string openError;
  if (format.empty()) throw InputError(file, "", std::string(kPhotoFormats) + "; its first bytes are none of these");
  return decode(
      [&] {
        auto in = OIIO::ImageInput::create(format);
        OIIO::ImageSpec spec;
        if (in && !in->open(file, spec)) {
          openError = in->geterror();
          in.reset();
        }
        return in;
      },
      openError, file, bytesPerPixel, use);
}

cv::Mat decodePhoto(const std::string& name, const void* data, size_t size, double bytesPerPixel, const std::string& use) {
  const std::string format = sniffFormat(static_cast<const unsigned char*>(data), size);
  if (format.empty()) throw InputError(name, "", std::string(kPhotoFormats) + "; its first bytes are none of these");
  OIIO::Filesystem::IOMemReader mem(data, size);
  std::string openError;
  return decode(
      [&] {
        auto in = OIIO::ImageInput::create(format, false, nullptr, &mem);
        OIIO::ImageSpec spec;
        if (in && !(in->set_ioproxy(&mem) && in->open(name, spec))) {
          openError = in->geterror();
          in.reset();
        }
        return in;
      },
      openError, name, bytesPerPixel, use);
}

}  // namespace knit
