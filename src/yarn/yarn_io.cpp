#include "yarn/yarn_io.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"

namespace knit {

using json = nlohmann::json;

YarnParams readYarnParams(JsonObject& o, std::vector<std::string>* warnings) {
  constexpr double kBig = 1e6;
  YarnParams y;
  y.plyCount = o.integer("ply_count", y.plyCount, 1, 64);
  y.fibersPerPly = o.integer("fibers_per_ply", y.fibersPerPly, 1, 5000);
  y.fiberRadiusX = o.num("fiber_radius_x_mm", y.fiberRadiusX, 0, 1, true);
  y.fiberRadiusY = o.num("fiber_radius_y_mm", y.fiberRadiusY, 0, 1, true);
  y.fiberPitch = o.num("fiber_pitch_mm", y.fiberPitch, -kBig, kBig);
  y.plyRadiusX = o.num("ply_radius_x_mm", y.plyRadiusX, 0, 50, true);
  y.plyRadiusY = o.num("ply_radius_y_mm", y.plyRadiusY, 0, 50, true);
  y.plyPitch = o.num("ply_pitch_mm", y.plyPitch, -kBig, kBig);
  y.plyTwistRadius = o.num("ply_twist_radius_mm", y.plyTwistRadius, 0, 50);
  y.migration = o.num("migration", y.migration, 0, 10);
  y.jitterZ = o.num("jitter_z_mm", y.jitterZ, 0, 10);
  y.jitterXY = o.num("jitter_xy_mm", y.jitterXY, 0, 10);
  y.helixResolution = o.integer("helix_resolution", y.helixResolution, 4, 512);
  y.mapping = o.str("helix_mapping", "local", {"local", "global"}) == "global" ? HelixMapping::GlobalAxis
                                                                             : HelixMapping::LocalFrame;
  FlyawayParams& f = y.flyaways;
  f.count = o.integer("flyaway_count", f.count, 0, 100000);
  f.referenceLengthMm = o.num("flyaway_reference_length_mm", f.referenceLengthMm, 0, kBig, true);
  f.loopProbability = o.num("loop_probability", f.loopProbability, 0, 1);
  f.hairAngle = o.num("hair_angle_rad", f.hairAngle, -M_PI, M_PI);
  f.hairLength = o.num("hair_length_mm", f.hairLength, 0, kBig, true);
  f.squeeze = o.num("hair_squeeze", f.squeeze, 0, 10);
  f.loopLength = o.num("loop_length_mm", f.loopLength, 0, kBig, true);
  f.loopDistanceMean = o.num("loop_distance_mean", f.loopDistanceMean, -kBig, kBig);
  f.loopDistanceStd = o.num("loop_distance_std", f.loopDistanceStd, 0, kBig);
  CordParams& c = y.cord;
  c.count = o.integer("cord_count", c.count, 1, 16);
  c.pitch = o.num("cord_pitch_mm", c.pitch, -kBig, kBig);
  c.twistRadius = o.num("cord_twist_radius_mm", c.twistRadius, 0, 50);
  y.seed = o.u64("seed", y.seed);

  for (const ParamIssue& issue : checkYarnParams(y)) {
    if (issue.fatal) o.fail(o.path(issue.key), issue.message);
    if (warnings) warnings->push_back(o.file() + ": " + o.path(issue.key) + ": " + issue.message);
  }
  return y;
}

YarnParams loadYarnFile(const std::filesystem::path& file, std::vector<std::string>* warnings) {
  const json j = parseJson(readTextFile(file, "yarn file"), file.string());
  JsonObject o(j, "", file.string());
  YarnParams p = readYarnParams(o, warnings);
  o.finish();
  return p;
}

std::string yarnParamsJson(const YarnParams& y) {
  json j;
  j["ply_count"] = y.plyCount;
  j["fibers_per_ply"] = y.fibersPerPly;
  j["fiber_radius_x_mm"] = y.fiberRadiusX;
  j["fiber_radius_y_mm"] = y.fiberRadiusY;
  j["fiber_pitch_mm"] = y.fiberPitch;
  j["ply_radius_x_mm"] = y.plyRadiusX;
  j["ply_radius_y_mm"] = y.plyRadiusY;
  j["ply_pitch_mm"] = y.plyPitch;
  j["ply_twist_radius_mm"] = y.plyTwistRadius;
  j["migration"] = y.migration;
  j["jitter_z_mm"] = y.jitterZ;
  j["jitter_xy_mm"] = y.jitterXY;
  j["helix_resolution"] = y.helixResolution;
  j["helix_mapping"] = y.mapping == HelixMapping::GlobalAxis ? "global" : "local";
  j["flyaway_count"] = y.flyaways.count;
  j["flyaway_reference_length_mm"] = y.flyaways.referenceLengthMm;
  j["loop_probability"] = y.flyaways.loopProbability;
  j["hair_angle_rad"] = y.flyaways.hairAngle;
  j["hair_length_mm"] = y.flyaways.hairLength;
  j["hair_squeeze"] = y.flyaways.squeeze;
  j["loop_length_mm"] = y.flyaways.loopLength;
  j["loop_distance_mean"] = y.flyaways.loopDistanceMean;
  j["loop_distance_std"] = y.flyaways.loopDistanceStd;
  j["cord_count"] = y.cord.count;
  j["cord_pitch_mm"] = y.cord.pitch;
  j["cord_twist_radius_mm"] = y.cord.twistRadius;
  j["seed"] = y.seed;
  return j.dump(2) + "\n";
}

void saveYarnFile(const std::filesystem::path& file, const YarnParams& p) { writeFileAtomically(file, yarnParamsJson(p)); }

void writeFibersObj(const std::filesystem::path& file, const FiberSet& fibers) {
  AtomicFile out(file);
  {
    std::ofstream os(out.tempPath(), std::ios::binary);
    os << "# knityarn fibers: " << fibers.size() << " polylines, millimeters\n";
    char buf[96];
    for (const Fiber& f : fibers)
      for (const auto& p : f.points) {
        int n = std::snprintf(buf, sizeof buf, "v %.6g %.6g %.6g\n", p.x(), p.y(), p.z());
        os.write(buf, n);
      }
    size_t base = 1;
    for (const Fiber& f : fibers) {
      os << "l";
      for (size_t i = 0; i < f.points.size(); ++i) os << ' ' << base + i;
      os << '\n';
      base += f.points.size();
    }
    if (!os) throw std::runtime_error(file.string() + ": write failed");
  }
  out.commit();
}

namespace {
#pragma pack(push, 1)
struct BccHeader {
  char sign[3];
  unsigned char byteCount;
  char curveType[2];
  char dimensions;
  char upDimension;
  uint64_t curveCount;
  uint64_t totalControlPointCount;
  char fileInfo[40];
};
#pragma pack(pop)
static_assert(sizeof(BccHeader) == 64, "BCC header is 64 bytes");
}  // namespace

void writeFibersBcc(const std::filesystem::path& file, const FiberSet& fibers) {
  BccHeader h{};
  std::memcpy(h.sign, "BCC", 3);
  h.byteCount = 0x44;
  std::memcpy(h.curveType, "C0", 2);
  h.dimensions = 3;
  h.upDimension = 2;
  h.curveCount = fibers.size();
  for (const Fiber& f : fibers) h.totalControlPointCount += f.points.size();
  std::strncpy(h.fileInfo, "knityarn fibers, millimeters", sizeof h.fileInfo - 1);
  AtomicFile out(file);
  {
    std::ofstream os(out.tempPath(), std::ios::binary);
    os.write(reinterpret_cast<const char*>(&h), sizeof h);
    for (const Fiber& f : fibers) {
      int32_t n = int32_t(f.points.size());
      os.write(reinterpret_cast<const char*>(&n), 4);
      for (const auto& p : f.points) os.write(reinterpret_cast<const char*>(p.data()), 12);
    }
    if (!os) throw std::runtime_error(file.string() + ": write failed");
  }
  out.commit();
}

FiberSet readFibersBcc(const std::filesystem::path& file, float radius) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "", "cannot open the BCC file");
  BccHeader h;
  if (!in.read(reinterpret_cast<char*>(&h), sizeof h) || std::memcmp(h.sign, "BCC", 3) != 0 || h.byteCount != 0x44)
    throw InputError(file.string(), "header", "expected a BCC file with 4-byte integers and floats (\"BCC\", 0x44)");
  if (h.dimensions != 3) throw InputError(file.string(), "header", "expected 3 dimensions");
  if (std::memcmp(h.curveType, "C0", 2) != 0 && std::memcmp(h.curveType, "PL", 2) != 0)
    throw InputError(file.string(), "header", "expected curve type C0 or PL");
  FiberSet fibers(h.curveCount);
  uint64_t total = 0;
  for (uint64_t c = 0; c < h.curveCount; ++c) {
    int32_t n;
    if (!in.read(reinterpret_cast<char*>(&n), 4)) throw InputError(file.string(), "curve " + std::to_string(c), "file ends early");
    size_t count = size_t(n < 0 ? -int64_t(n) : n);
    fibers[c].points.resize(count);
    fibers[c].radiusX = fibers[c].radiusY = radius;
    if (!in.read(reinterpret_cast<char*>(fibers[c].points.data()), std::streamsize(12 * count)))
      throw InputError(file.string(), "curve " + std::to_string(c), "file ends early");
    total += count;
  }
  if (total != h.totalControlPointCount)
    throw InputError(file.string(), "header", "point count " + std::to_string(h.totalControlPointCount) + " does not match the curves' " + std::to_string(total));
  return fibers;
}

}  // namespace knit
