#include "scene/mitsuba_export.h"

#include <cmath>
#include <fstream>
#include <stdexcept>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "render/integrator.h"

namespace knit {
namespace {

/// Mitsuba's VOL format: "VOL", version 3, encoding 1 (float32), resolution, channels,
/// bounding box, then the data with x fastest and channels interleaved.
void writeVol(const std::filesystem::path& file, int nx, int ny, int nz, int channels, const Eigen::Vector3f& lo,
              const Eigen::Vector3f& hi, const std::vector<float>& data) {
  AtomicFile out(file);
  {
    std::ofstream os(out.tempPath(), std::ios::binary);
    os.write("VOL", 3);
    const char version = 3;
    os.write(&version, 1);
    const int32_t header[5] = {1, nx, ny, nz, channels};
    os.write(reinterpret_cast<const char*>(header), sizeof header);
    const float bbox[6] = {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()};
    os.write(reinterpret_cast<const char*>(bbox), sizeof bbox);
    os.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size() * sizeof(float)));
    if (!os) throw std::runtime_error(file.string() + ": write failed");
  }
  out.commit();
}

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json rgb(const Rgb& c) { return {c.x(), c.y(), c.z()}; }

}  // namespace

std::string mitsubaExportRefusal(const Scene& sc) {
  const FiberObject& obj = sc.object;
  if (obj.kind == FiberObject::Kind::KnitPatch && !obj.stripes.empty())
    return "the export writes one albedo for the whole medium; this scene's stripes give it an albedo grid";
  if (obj.phaseFunction == PhaseKind::SggxDiffuse)
    return "Mitsuba 3's sggx phase function has no diffuse flakes: export with phase_function sggx or isotropic";
  if (obj.phaseFunction == PhaseKind::FiberMicroflake)
    return "Mitsuba 3 has no fiber microflake phase function: export with phase_function sggx or isotropic";
  if (obj.phaseFunction == PhaseKind::Sggx && obj.isotropicExtinction)
    return "Mitsuba 3 scales an SGGX medium's extinction by the projected area: export sggx with extinction fiber";
  return "";
}

void exportMitsuba(const Scene& sc, const FiberVolume& volume, const std::filesystem::path& dir) {
  if (volume.hasAlbedo())
    throw std::invalid_argument("the export writes one albedo for the whole medium; this scene's stripes give it an albedo grid");
  if (const std::string why = mitsubaExportRefusal(sc); !why.empty()) throw std::invalid_argument(why);
  std::filesystem::create_directories(dir);
  const double h = volume.voxelSize();
  Eigen::Vector3f lo, hi;
  volume.worldBounds(lo, hi);
  const int nx = int(std::lround((hi.x() - lo.x()) / h)), ny = int(std::lround((hi.y() - lo.y()) / h)),
            nz = int(std::lround((hi.z() - lo.z()) / h));
  const FiberObject& obj = sc.object;
  const bool sggx = obj.phaseFunction == PhaseKind::Sggx;
  const float k = fiberExtinctionScale(obj.yarn, obj.densityScale);
  // Mitsuba multiplies sigma_t by the SGGX projected area sqrt(w^T S w) itself, so for SGGX
  // the grid holds k rho / pi (knitrender's k rho sqrt(w^T S w) / pi); for isotropic
  // scattering, k rho / 4.
  const float perDensity = sggx ? float(1 / M_PI) : meanProjectedArea(obj.material());
  const float g = float(sc.object.roughness);
  std::vector<float> sigma(size_t(nx) * ny * nz, 0.f), S(size_t(nx) * ny * nz * 6, 0.f);
  FiberVolume::Sampler s(volume);
  Eigen::Vector3f dir3;
  Eigen::Matrix3f T, M;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        // Voxel centres lie half a voxel inside the bounding box.
        const Eigen::Vector3f p = lo + float(h) * Eigen::Vector3f(x + 0.5f, y + 0.5f, z + 0.5f);
        const size_t i = (size_t(z) * ny + y) * nx + x;
        const float rho = s.lookup(p, dir3);
        if (rho > 0) {
          sigma[i] = k * rho * perDensity;
          if (s.directionTensor(p, T)) M = Eigen::Matrix3f::Identity() - (1 - g * g) * T;
          else M = g * g * dir3 * dir3.transpose() + (Eigen::Matrix3f::Identity() - dir3 * dir3.transpose());
        } else {
          M = Eigen::Matrix3f::Identity();
        }
        const float six[6] = {M(0, 0), M(1, 1), M(2, 2), M(0, 1), M(0, 2), M(1, 2)};
        std::copy(six, six + 6, &S[i * 6]);
      }
  writeVol(dir / "sigma_t.vol", nx, ny, nz, 1, lo, hi, sigma);
  writeVol(dir / "S.vol", nx, ny, nz, 6, lo, hi, S);

  nlohmann::json j;
  j["camera"] = {{"position", vec(sc.camera.position)}, {"target", vec(sc.camera.target)}, {"up", vec(sc.camera.up)},
                 {"fov_deg", sc.camera.fovDeg}, {"resolution", {sc.camera.width, sc.camera.height}}};
  j["lights"] = nlohmann::json::array();
  for (const LightSpec& l : sc.lights) {
    if (l.type == LightSpec::Type::Sun) j["lights"].push_back({{"type", "sun"}, {"direction", vec(l.direction)}, {"irradiance", rgb(l.color)}});
    else if (l.type == LightSpec::Type::Environment) j["lights"].push_back({{"type", "environment"}, {"radiance", rgb(l.color)}});
    else j["lights"].push_back({{"type", "sphere"}, {"position", vec(l.position)}, {"radius_mm", l.radius}, {"radiance", rgb(l.color)}});
  }
  j["ground"] = {{"enabled", sc.ground.enabled}, {"height_mm", sc.ground.heightMm}, {"albedo", rgb(sc.ground.albedo)}};
  j["medium"] = {{"bbox_min", vec(lo.cast<double>())}, {"bbox_max", vec(hi.cast<double>())}, {"albedo", rgb(sc.object.albedo)},
                 {"resolution", {nx, ny, nz}}, {"voxel_size_mm", h}};
  j["phase"] = sc.object.phaseFunction == PhaseKind::Isotropic ? "isotropic" : "sggx";
  j["integrator"] = {{"spp", sc.integrator.spp}, {"max_depth", sc.integrator.maxDepth}, {"rr_depth", sc.integrator.rrDepth}};
  writeFileAtomically(dir / "scene.json", j.dump(2) + "\n");
}

std::vector<std::filesystem::path> mitsubaExportFiles(const std::filesystem::path& dir) {
  return {dir / "sigma_t.vol", dir / "S.vol", dir / "scene.json"};
}

}  // namespace knit
