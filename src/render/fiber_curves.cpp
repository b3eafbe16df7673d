#include "render/fiber_curves.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace knit {

struct FiberCurves::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<float> vertices;      // x, y, z, radius
  std::vector<unsigned> indices;    // first vertex of each segment
  std::vector<Eigen::Vector3f> palette;     // albedos, when fibers came with one
  std::vector<uint16_t> segmentColor;       // index into palette, per segment
  bool colored = false;
  size_t bytes = 0;
  bool committed = false;

  Impl() {
    device = rtcNewDevice(nullptr);
    if (!device) throw std::runtime_error("Embree: cannot create a device (error " + std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
  }
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

FiberCurves::FiberCurves() : impl_(std::make_unique<Impl>()) {}
FiberCurves::~FiberCurves() = default;
FiberCurves::FiberCurves(FiberCurves&&) noexcept = default;
FiberCurves& FiberCurves::operator=(FiberCurves&&) noexcept = default;

void FiberCurves::addFibers(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
                            const Eigen::Vector3f& albedo) {
  Impl& m = *impl_;
  if (!m.colored && !m.indices.empty()) throw std::logic_error("FiberCurves: fibers with an albedo after fibers without one");
  m.colored = true;
  size_t c = 0;
  while (c < m.palette.size() && m.palette[c] != albedo) ++c;
  if (c == m.palette.size()) {
    if (c >= 0xffff) throw std::length_error("FiberCurves: more than 65535 albedos");
    m.palette.push_back(albedo);
  }
  addSegments(fibers, lo, hi);
  m.segmentColor.resize(m.indices.size(), uint16_t(c));
}

void FiberCurves::addFibers(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  if (impl_->colored) throw std::logic_error("FiberCurves: fibers without an albedo after fibers with one");
  addSegments(fibers, lo, hi);
}

void FiberCurves::addSegments(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  if (impl_->committed) throw std::logic_error("FiberCurves::addFibers after commit");
  auto& V = impl_->vertices;
  auto& I = impl_->indices;
  for (const Fiber& f : fibers) {
    const float radius = std::sqrt(f.radiusX * f.radiusY);
    bool open = false;  // whether the previous segment's end vertex is already stored
    for (size_t i = 0; i + 1 < f.points.size(); ++i) {
      const Eigen::Vector3f mid = 0.5f * (f.points[i] + f.points[i + 1]);
      if ((mid.array() < lo.array()).any() || (mid.array() > hi.array()).any()) {
        open = false;
        continue;
      }
      if (!open) {
        V.insert(V.end(), {f.points[i].x(), f.points[i].y(), f.points[i].z(), radius});
      }
      I.push_back(unsigned(V.size() / 4 - 1));
      V.insert(V.end(), {f.points[i + 1].x(), f.points[i + 1].y(), f.points[i + 1].z(), radius});
      open = true;
    }
  }
  if (V.size() / 4 > 0xffffffffull) throw std::length_error("FiberCurves: more than 2^32 vertices");
}

void FiberCurves::commit() {
  Impl& m = *impl_;
  if (m.committed) return;
  m.scene = rtcNewScene(m.device);
  rtcSetSceneBuildQuality(m.scene, RTC_BUILD_QUALITY_MEDIUM);
  if (!m.indices.empty()) {
    RTCGeometry g = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE);
    const size_t nv = m.vertices.size() / 4;
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), nv));
    auto* ix = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, sizeof(unsigned), m.indices.size()));
    if (!v || !ix) throw std::runtime_error("Embree: cannot allocate the curve buffers");
    std::memcpy(v, m.vertices.data(), m.vertices.size() * sizeof(float));
    std::memcpy(ix, m.indices.data(), m.indices.size() * sizeof(unsigned));
    m.bytes = m.vertices.size() * sizeof(float) + m.indices.size() * sizeof(unsigned);
    rtcCommitGeometry(g);
    rtcAttachGeometry(m.scene, g);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(m.scene);
  if (rtcGetDeviceError(m.device) != RTC_ERROR_NONE) throw std::runtime_error("Embree: building the curve BVH failed");
  // Vertices and indices stay: a hit's tangent is its segment's direction.
  m.committed = true;
}

size_t FiberCurves::segments() const { return impl_->indices.size(); }
size_t FiberCurves::memoryBytes() const { return impl_->bytes; }

namespace {
void setRay(RTCRay& r, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tMin, float tMax) {
  r.org_x = o.x();
  r.org_y = o.y();
  r.org_z = o.z();
  r.dir_x = d.x();
  r.dir_y = d.y();
  r.dir_z = d.z();
  r.tnear = tMin;
  r.tfar = tMax;
  r.time = 0;
  r.mask = 0xffffffffu;
  r.id = 0;
  r.flags = 0;
}
}  // namespace

bool FiberCurves::intersect(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tMin, float tMax, Hit& hit) const {
  const Impl& m = *impl_;
  if (!m.committed) throw std::logic_error("FiberCurves::intersect before commit");
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  setRay(rh.ray, o, d, tMin, tMax);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(m.scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  hit.t = rh.ray.tfar;
  Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  const unsigned v0 = m.indices[rh.hit.primID];
  const float* a = &m.vertices[4 * size_t(v0)];
  Eigen::Vector3f t(a[4] - a[0], a[5] - a[1], a[6] - a[2]);
  hit.tangent = t.normalized();
  n -= n.dot(hit.tangent) * hit.tangent;  // the cone's slope is tiny; keep n across the axis
  if (n.squaredNorm() < 1e-30f) n = d.unitOrthogonal();
  n.normalize();
  hit.normal = n.dot(d) > 0 ? Eigen::Vector3f(-n) : n;
  hit.hasAlbedo = m.colored;
  if (m.colored) hit.albedo = m.palette[m.segmentColor[rh.hit.primID]];
  return true;
}

bool FiberCurves::occluded(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tMin, float tMax) const {
  const Impl& m = *impl_;
  if (!m.committed) throw std::logic_error("FiberCurves::occluded before commit");
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  setRay(r, o, d, tMin, tMax);
  rtcOccluded1(m.scene, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar to -inf on a hit
}

}  // namespace knit
