#include "yarn/yarn_io.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/param_table.h"
#include "core/text_file.h"

namespace knit {

using json = nlohmann::json;

namespace {

constexpr double kBig = 1e6;  // the bound on lengths with no natural one, so arithmetic stays finite

/// The raw yarn of Alg. 1 (Table 5.1's fiber and ply parameters) and the generator's own.
const ParamTable<YarnParams>& rawYarnTable() {
  using Y = YarnParams;
  static const ParamTable<Y> t = {
      Param<Y>{"ply_count", &Y::plyCount}.in(1, 64).sym("n")
          .means("plies in the yarn: N of the ply level").from("Eq. 5.2"),
      Param<Y>{"fibers_per_ply", &Y::fibersPerPly}.in(1, 5000).sym("m")
          .means("fibers in each ply: N of the fiber level").from("Eq. 5.3"),
      Param<Y>{"fiber_radius_x_mm", &Y::fiberRadiusX}.in(0, 1, true).inUnit("mm").sym("t_x")
          .means("fiber ellipse radius (the larger)").from("Table 5.1"),
      Param<Y>{"fiber_radius_y_mm", &Y::fiberRadiusY}.in(0, 1, true).inUnit("mm").sym("t_y")
          .means("fiber ellipse radius").from("Table 5.1"),
      Param<Y>{"fiber_pitch_mm", &Y::fiberPitch}.in(-kBig, kBig).inUnit("mm").sym("α")
          .means("pitch of the fiber helix in a ply: α_h of the fiber level").from("Eq. 5.7"),
      Param<Y>{"ply_radius_x_mm", &Y::plyRadiusX}.in(0, 50, true).inUnit("mm").sym("r_x")
          .means("long radius of the ply ellipse: the fibers' disc r, its x scaled by e = r_x / r_y").from("Eq. 5.3, Alg. 1 line 12"),
      Param<Y>{"ply_radius_y_mm", &Y::plyRadiusY}.in(0, 50, true).inUnit("mm").sym("r_y")
          .means("short radius, toward the yarn centre").from("Alg. 1 line 12"),
      Param<Y>{"ply_pitch_mm", &Y::plyPitch}.in(-kBig, kBig).inUnit("mm").sym("α_ply")
          .means("pitch of the ply helix in the yarn: α_h of the ply level").from("Eq. 5.7"),
      Param<Y>{"ply_twist_radius_mm", &Y::plyTwistRadius}.in(0, 50).inUnit("mm").sym("R_ply")
          .means("radius of the ply helix: r of the plies' circle").from("Eq. 5.2"),
      Param<Y>{"migration", &Y::migration}.in(0, 10).sym("j")
          .means("fiber migration amplitude: s_i = 1 + j max(0, R_h) cos(2R_h + 2π R_h i/H)").from("Eq. 5.6"),
      Param<Y>{"jitter_z_mm", &Y::jitterZ}.in(0, 10).inUnit("mm").sym("j_z")
          .means("axial jitter of fiber vertices").from("Eq. 5.7"),
      Param<Y>{"jitter_xy_mm", &Y::jitterXY}.in(0, 10).inUnit("mm").sym("j_xy")
          .means("jitter of fiber start positions").from("Eq. 5.2–5.3"),
      Param<Y>{"helix_resolution", &Y::helixResolution}.in(4, 512).sym("H")
          .means("vertices per turn of the shortest helix (sets α_f of Eq. 5.1)").from("Eq. 5.4–5.7"),
      Param<Y>{"helix_mapping", choiceOf<Y, HelixMapping>(&Y::mapping, {{"local", HelixMapping::LocalFrame}, {"global", HelixMapping::GlobalAxis}})}
          .means("`local`: the seed's local-frame mapping; `global`: Zhao et al. 2016's shift orthogonal to the global axis").from("Fig. 5.4"),
      Param<Y>{"seed", &Y::seed}
          .means("seed of every random choice"),
  };
  return t;
}

/// A fourth level: yarns twisted into a cord (Fig. 5.17 d–e), Alg. 1 once more.
const ParamTable<CordParams>& cordTable() {
  using C = CordParams;
  static const ParamTable<C> t = {
      Param<C>{"cord_count", &C::count}.in(1, 16)
          .means("yarns twisted into a cord (1: no fourth level)").from("Alg. 1"),
      Param<C>{"cord_pitch_mm", &C::pitch}.in(-kBig, kBig).inUnit("mm")
          .means("pitch of the yarn helix in the cord").from("Eq. 5.7"),
      Param<C>{"cord_twist_radius_mm", &C::twistRadius}.in(0, 50).inUnit("mm")
          .means("radius of the yarn helix in the cord").from("Eq. 5.2"),
  };
  return t;
}

/// The flyaways of Alg. 2.
const ParamTable<FlyawayParams>& flyawayTable() {
  using F = FlyawayParams;
  static const ParamTable<F> t = {
      Param<F>{"flyaway_count", &F::count}.in(0, 100000).sym("g")
          .means("flyaways per reference length of yarn").from("Alg. 2 line 2"),
      Param<F>{"flyaway_reference_length_mm", &F::referenceLengthMm}.in(0, kBig, true).inUnit("mm")
          .means("the length g refers to: what a 2000x600 yarn photo shows at 12 µm per pixel; a longer yarn gets proportionally more"),
      Param<F>{"loop_probability", &F::loopProbability}.in(0, 1).sym("p_l")
          .means("probability that a flyaway is a loop").from("Alg. 2 line 3"),
      Param<F>{"hair_angle_rad", &F::hairAngle}.in(-M_PI, M_PI).inUnit("rad").sym("β")
          .means("rotation of a hair about its lowest point").from("Alg. 2 line 14"),
      Param<F>{"hair_length_mm", &F::hairLength}.in(0, kBig, true).inUnit("mm").sym("l_hair")
          .means("hair length, drawn as l_hair + 0.05 R").from("Alg. 2 line 8"),
      Param<F>{"hair_squeeze", &F::squeeze}.in(0, 10).sym("s")
          .means("scale of a hair along the yarn axis before its rotation").from("Alg. 2 line 14"),
      Param<F>{"loop_length_mm", &F::loopLength}.in(0, kBig, true).inUnit("mm").sym("l_loop")
          .means("loop length, drawn as l_loop + 0.01 R").from("Alg. 2 line 6"),
      Param<F>{"loop_distance_mean", &F::loopDistanceMean}.in(-kBig, kBig).sym("d_mean")
          .means("mean of d in o_i = d sin(iπ/(j−1)) (v_x, v_y, 0)").from("Eq. 5.8"),
      Param<F>{"loop_distance_std", &F::loopDistanceStd}.in(0, kBig).sym("d_std")
          .means("standard deviation of d").from("Eq. 5.8"),
  };
  return t;
}

/// A yarn table as docs/yarn-format.md shows it: with the seed's symbol and the Table 5.B.1
/// interval of each learnable parameter.
template <class S>
std::string yarnDocTable(const ParamTable<S>& table) {
  const S defaults{};
  std::string t = "| key | Table 5.1 | type | unit | default | Table 5.B.1 | meaning | seed |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const Param<S>& p : table) {
    double lo, hi;
    const std::string interval = tableInterval(p.key, lo, hi) ? docInterval(lo, hi, false, false) : "—";
    t += "| `" + p.key + "` | " + (p.symbol.empty() ? "—" : p.symbol) + " | " + docType(p) + " | " + (p.unit.empty() ? "—" : p.unit) +
         " | " + docDefault(p, defaults) + " | " + interval + " | " + docCell(p.meaning) + " | " + (p.source.empty() ? "—" : p.source) + " |\n";
  }
  return t;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> yarnFormatTables() {
  return {{"yarn:yarn", yarnDocTable(rawYarnTable())},
          {"yarn:cord", yarnDocTable(cordTable())},
          {"yarn:flyaways", yarnDocTable(flyawayTable())}};
}

YarnParams readYarnParams(JsonObject& o, std::vector<std::string>* warnings) {
  YarnParams y;
  readParams(o, y, rawYarnTable());
  readParams(o, y.flyaways, flyawayTable());
  readParams(o, y.cord, cordTable());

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
  json j = json::object();
  writeParams(y, rawYarnTable(), j);
  writeParams(y.flyaways, flyawayTable(), j);
  writeParams(y.cord, cordTable(), j);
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
