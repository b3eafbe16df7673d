#include "render/integrator.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "core/random.h"
#include "render/camera.h"
#include "render/fiber_bsdf.h"
#include "render/fiber_curves.h"
#include "render/medium.h"
#include "render/frame.h"
#include "render/phase/phase.h"
#include "render/ray.h"
#include "render/sphere_light.h"

namespace knit {
namespace {

using namespace transport;

float powerHeuristic(float a, float b) { return a * a / (a * a + b * b); }

/// Everything a path needs, shared read-only by all threads.
struct Context {
  const RenderSpec& spec;
  Camera camera;
  Medium medium;
  std::vector<SphereLight> spheres;
  bool ground;
  float groundZ;
  Rgb groundAlbedo;
  int maxDepth, rrDepth;
  const FiberCurves* curves = nullptr;  // set: fibers are explicit curves, not the medium
  RoughSpecular fiberBrdf{0.25f};
  std::vector<const BtfSurface*> surfaces = {};  // patches drawn as BTF surfaces
  // Shadow-ray roulette (nextEvent): a light sample whose contribution before its
  // transmittance is below this radiance is traced with probability contribution / reference;
  // 0: every light sample is traced. Set from a pilot (shadowReference).
  float shadowReference = 0;
};

// A pilot's tallies of the shadow rays through the medium, while the pilot runs on a thread.
struct ShadowTally {
  uint64_t rays = 0, lookups = 0;
  double t2 = 0;  // sum of the transmittance's square
};
thread_local ShadowTally* tShadowTally = nullptr;

// A pixel's samples: their sum and sum of squares over the n finite ones (a non-finite sample
// is left out of both and counted by the caller).
struct PixelSum {
  Eigen::Array3d sum = Eigen::Array3d::Zero(), sum2 = Eigen::Array3d::Zero();
  int n = 0;
  void add(const Rgb& L) {
    if (!L.allFinite()) return;
    ++n;
    sum += L.cast<double>();
    sum2 += L.cast<double>().square();
  }
  /// The unbiased per-sample variance, per channel (n > 1).
  Eigen::Array3d sampleVariance() const { return (sum2 / n - (sum / n).square()).max(0.0) * (double(n) / (n - 1)); }
};

/// The BTF queries of a batch of samples, per surface: each with the weight its value is
/// multiplied by and the sample it adds to.
struct SurfaceBatch {
  struct Queue {
    std::vector<BtfQuery> queries;
    std::vector<Rgb> weights;
    std::vector<uint32_t> samples;
  };
  std::vector<Queue> queues;  // one per surface of the context
  void clear(size_t surfaces) {
    queues.resize(surfaces);
    for (Queue& q : queues) {
      q.queries.clear();
      q.weights.clear();
      q.samples.clear();
    }
  }
};

constexpr float kFiberOffset = 1e-4f;  // mm off a fiber surface for the next ray (fibers are ~0.01 mm)

float intersectGround(const Context& C, const Ray& r) {
  if (!C.ground || r.d.z() == 0) return kInf;
  float t = (C.groundZ - r.o.z()) / r.d.z();
  return t > 1e-4f ? t : kInf;
}

/// The ray's crossing of a BTF surface's rectangle, if any, and which surface it is.
float intersectSurface(const Context& C, const Ray& r, const BtfSurface** hit = nullptr) {
  if (C.surfaces.empty() || r.d.z() == 0) return kInf;
  const float t = -r.o.z() / r.d.z();
  if (!(t > 1e-4f)) return kInf;
  const Vec3 p = r.at(t);
  for (const BtfSurface* s : C.surfaces)
    if (p.x() >= s->lo.x() && p.x() <= s->hi.x() && p.y() >= s->lo.y() && p.y() <= s->hi.y()) {
      if (hit) *hit = s;
      return t;
    }
  return kInf;
}

/// Scattering at a vertex: the phase function of the medium or the ground's Lambertian BRDF
/// (times the cosine), with its pdf for MIS.
struct Vertex {
  Vec3 x, wi;
  bool surface;
  bool fiberSurface = false;  // a hit on an explicit fiber curve
  Vec3 n;     // surface normal, facing wi
  Vec3 fdir;  // fiber direction
  std::optional<PointPhase> phase;  // a scattering in the medium: its phase function there
  float f(const Context& C, const Vec3& wo, float& pdf, Rng& rng) const {
    if (phase) return evalPhase(*phase, wi, wo, rng, pdf);
    if (fiberSurface) {
      pdf = C.fiberBrdf.pdf(n, wi, wo);
      return C.fiberBrdf.eval(n, wi, wo);
    }
    // The ground: Lambertian, sampled by the cosine.
    float c = std::max(0.f, n.dot(wo));
    pdf = float(c / M_PI);
    return pdf;  // albedo applied by the caller
  }
};

// Next-event estimation toward every light. With `perSun`, each sun's contribution times
// `beta` goes to its own entry (one path lights a texel for every light direction of a BTF
// view) instead of the sum.
//
// The environment, a constant radiance, is sampled here only where `environment` is set (the
// caller's vertices whose scattering has no pdf: diffuse flakes). Elsewhere the phase
// function's or the BRDF's own sample reaches it with weight 1: their f / pdf is 1 (or the
// albedo) in every direction, so only visibility varies, where a uniform light sample varies
// with the strongly peaked fiber phase function and costs a shadow ray more. pbrt-v4 leaves
// uniform infinite lights out of light sampling in the same way wherever the BSDF's sample
// can find them (UniformInfiniteLight::SampleLi with allowIncompletePDF).
Rgb nextEvent(const Context& C, FiberVolume::Sampler* vol, const Vertex& v, Rng& rng, Rgb* perSun = nullptr,
              const Rgb& beta = Rgb::Ones(), bool environment = true) {
  Rgb L = Rgb::Zero();
  const Vec3 offset = v.surface ? Vec3(v.n * 1e-3f) : v.fiberSurface ? Vec3(v.n * kFiberOffset) : Vec3::Zero();
  // Russian roulette on the light sample, before its shadow ray: unbiased (the expectation
  // stays the contribution), and it spends no tracking on samples that could add little. The
  // contribution's size is its root mean square over the channels, the measure of what its
  // roulette adds to the variance averaged over them (shadowReference). Returns the sample's
  // weight, 0 where it is not traced.
  auto roulette = [&](const Rgb& contribution) -> float {
    const float ref = C.shadowReference;
    if (ref <= 0 || perSun) return 1.f;
    const float c = std::sqrt((beta * contribution).square().mean());
    if (c >= ref) return 1.f;
    if (rng.uniformF() * ref >= c) return 0.f;
    return ref / c;
  };
  // The light sample's transmittance toward the light, times the roulette's weight. Where the
  // shadow ray crosses no medium (or is blocked before it) its test costs nearly nothing and
  // it is always traced; the roulette plays only for the others.
  auto shadow = [&](const Vec3& wl, float dist, const Rgb& contribution) -> float {
    Ray r{v.x + offset, wl};
    if (intersectGround(C, r) < dist || intersectSurface(C, r) < dist) return 0.f;
    if (C.curves) return C.curves->occluded(r.o, r.d, 0.f, dist) ? 0.f : 1.f;
    if (!vol || !C.medium.crosses(r, dist)) return 1.f;
    const float weight = roulette(contribution);
    if (weight == 0) return 0.f;
    const uint64_t lookups0 = tLookups;
    const float T = C.medium.transmittance(*vol, r, dist, rng);
    if (tShadowTally) {
      ++tShadowTally->rays;
      tShadowTally->lookups += tLookups - lookups0;
      tShadowTally->t2 += double(T) * T;
    }
    return weight * T;
  };
  for (size_t i = 0; i < C.spec.lights.size(); ++i) {
    const LightSpec& l = C.spec.lights[i];
    if (l.type == LightSpec::Type::Sun) {
      Vec3 wl = l.direction.cast<float>();
      float pdf, f = v.f(C, wl, pdf, rng);
      if (f <= 0) continue;
      const float T = shadow(wl, kInf, f * l.color);
      if (perSun)
        perSun[i] += beta * (f * T) * l.color;
      else
        L += f * T * l.color;
    } else if (l.type == LightSpec::Type::Environment && environment) {
      Vec3 wl = uniformSphere(rng);
      float pdf, f = v.f(C, wl, pdf, rng);
      if (f <= 0) continue;
      const Rgb c = f * powerHeuristic(kInv4Pi, pdf) / kInv4Pi * l.color;
      L += shadow(wl, kInf, c) * c;
    }
  }
  for (const SphereLight& s : C.spheres) {
    Vec3 wl;
    float dist, pl = s.sample(v.x, rng, wl, dist);
    float pdf, f = v.f(C, wl, pdf, rng);
    if (f <= 0) continue;
    const Rgb c = f * powerHeuristic(pl, pdf) / pl * s.L;
    L += shadow(wl, dist, c) * c;
  }
  return L;
}

/// A path that meets the BTF surface from above at x ends there: the light each light sends
/// to x (suns and spheres sampled toward them, the environment uniformly over the upper
/// hemisphere) times the BTF value, queued in `batch` for `sample` (scene/btf_surface.h).
void queueSurface(const Context& C, const BtfSurface& surface, const Vec3& x, const Vec3& wo, const Rgb& beta, Rng& rng,
                  SurfaceBatch& batch, uint32_t sample) {
  const int texel = surface.texelAt(x.x(), x.y());
  SurfaceBatch::Queue& q = batch.queues[std::find(C.surfaces.begin(), C.surfaces.end(), &surface) - C.surfaces.begin()];
  auto queue = [&](const Vec3& wl, const Rgb& w) {
    if (wl.z() <= 0) return;
    q.queries.push_back({texel, wl, wo});
    q.weights.push_back(w);
    q.samples.push_back(sample);
  };
  for (const LightSpec& l : C.spec.lights) {
    if (l.type == LightSpec::Type::Sun) {
      queue(l.direction.cast<float>(), beta * l.color);
    } else if (l.type == LightSpec::Type::Environment) {
      Vec3 wl = uniformSphere(rng);
      wl.z() = std::abs(wl.z());  // uniform on the upper hemisphere: pdf 1 / (2 pi)
      queue(wl, beta * l.color * float(2 * M_PI));
    }
  }
  for (const SphereLight& s : C.spheres) {
    Vec3 wl;
    float dist, pl = s.sample(x, rng, wl, dist);
    queue(wl, beta * s.L / pl);
  }
}

Rgb tracePath(const Context& C, FiberVolume::Sampler* vol, Ray ray, Rng& rng, uint64_t& events, Rgb* perSun = nullptr,
              SurfaceBatch* batch = nullptr, uint32_t sample = 0) {
  Rgb L = Rgb::Zero(), beta = Rgb::Ones();
  bool fromCamera = true;
  float prevPdf = 0;
  bool prevEnvironment = false;  // the previous vertex sampled the environment (nextEvent)
  for (int depth = 0;;) {
    // Nearest surface and sphere light along the ray.
    float tGround = intersectGround(C, ray), tLight = kInf;
    const SphereLight* hitLight = nullptr;
    for (const SphereLight& s : C.spheres) {
      float t;
      if (s.intersect(ray, t) && t < tLight) { tLight = t; hitLight = &s; }
    }
    const BtfSurface* surface = nullptr;
    const float tSurface = intersectSurface(C, ray, &surface);
    float tLimit = std::min({tGround, tLight, tSurface}), tHit;
    Vertex v;
    v.wi = -ray.d;
    FiberCurves::Hit fiber;
    if (C.curves && C.curves->intersect(ray.o, ray.d, 0.f, tLimit, fiber)) {
      v.x = ray.at(fiber.t);
      v.surface = false;
      v.fiberSurface = true;
      v.n = fiber.normal;
      v.fdir = fiber.tangent;
      beta *= fiber.hasAlbedo ? Rgb(fiber.albedo.array()) : C.medium.albedo;
    } else if (vol && C.medium.sampleCollision(*vol, ray, tLimit, rng, tHit, v.fdir)) {
      v.x = ray.at(tHit);
      v.surface = false;
      Eigen::Matrix3f T;
      const bool mixed = C.medium.phase.usesDirectionTensor() && vol->directionTensor(v.x, T);
      v.phase = C.medium.phase.at(v.fdir, mixed ? &T : nullptr);
      Vec3 voxelAlbedo;
      beta *= vol->albedo(v.x, voxelAlbedo) ? Rgb(voxelAlbedo.array()) : C.medium.albedo;
    } else if (tSurface < tLight && tSurface < tGround) {
      // The BTF surface: lit from above; its underside is black.
      if (ray.d.z() < 0 && batch && ++depth <= C.maxDepth) {
        ++events;
        queueSurface(C, *surface, ray.at(tSurface), -ray.d, beta, rng, *batch, sample);
      }
      break;
    } else if (tLight < tGround) {
      float w = fromCamera ? 1.f : powerHeuristic(prevPdf, hitLight->pdf(ray.o));
      L += beta * w * hitLight->L;
      break;
    } else if (tGround < kInf) {
      v.x = ray.at(tGround);
      v.surface = true;
      v.n = ray.d.z() < 0 ? Vec3::UnitZ() : Vec3(-Vec3::UnitZ());
      beta *= C.groundAlbedo;
    } else {
      for (const LightSpec& l : C.spec.lights)
        if (l.type == LightSpec::Type::Environment)
          L += beta * (fromCamera || !prevEnvironment ? 1.f : powerHeuristic(prevPdf, kInv4Pi)) * l.color;
      break;
    }
    if (++depth > C.maxDepth) break;
    ++events;

    // Next-event estimation: the environment only where the scattering has no pdf.
    prevEnvironment = v.phase && !hasPdf(*v.phase);
    L += beta * nextEvent(C, vol, v, rng, perSun, beta, prevEnvironment);

    // Continue the path by sampling the phase function or the BRDF (weight f / pdf = 1;
    // the albedo was applied above).
    Vec3 wo;
    if (v.fiberSurface) {
      const float w = C.fiberBrdf.sample(v.n, v.wi, rng, wo, prevPdf);
      if (w <= 0) break;
      beta *= w;
      ray = {v.x + v.n * kFiberOffset, wo};
    } else if (v.surface) {
      float r = std::sqrt(rng.uniformF()), phi = float(2 * M_PI) * rng.uniformF();
      Vec3 t, b;
      orthonormalBasis(v.n, t, b);
      wo = (r * std::cos(phi) * t + r * std::sin(phi) * b + std::sqrt(std::max(0.f, 1 - r * r)) * v.n).normalized();
      prevPdf = float(v.n.dot(wo) / M_PI);
      ray = {v.x + v.n * 1e-3f, wo};
    } else {
      prevPdf = samplePhase(*v.phase, v.wi, rng, wo);  // 0 where it has no pdf: no MIS
      ray = {v.x, wo};
    }
    fromCamera = false;

    // Russian roulette.
    if (depth >= C.rrDepth) {
      float q = std::min(0.95f, beta.maxCoeff());
      if (rng.uniformF() >= q) break;
      beta /= q;
    }
  }
  return L;
}

}  // namespace

float meanProjectedArea(const FiberMaterial& m) { return PhaseFunction(m.phase, m.roughness).mean(); }

int majorantBlock(const FiberVolume& volume, int requested) {
  if (requested > 0) return requested;
  for (int side : {2, 4})
    if (4.0 * double(volume.majorantCellCount(side)) <= double(volume.memoryBytes()) / 8) return side;
  return 8;
}

namespace {

// Runs body(item) for every item in [0, count) through TBB on the options' threads (at most
// the machine's, tbb::info::default_concurrency), none of them the calling thread: it reports
// the share of items done as the stage "render" every pollMs meanwhile, and is woken as soon as
// the last item ends, so a short render is not held to the poll's period. Items are handed out
// one at a time (simple_partitioner, grain 1), so a slow tile does not hold back a whole chunk.
// A progress callback that asks to stop sets `stop`: items not begun are skipped, bodies that
// watch it return early, and Cancelled is thrown once they end. A body's exception is rethrown.
void parallelItems(const RenderOptions& opt, int count, const std::function<void(int)>& body, std::atomic<bool>& stop,
                   int pollMs) {
  const int cap = std::max(1, tbb::info::default_concurrency());
  const int n = std::clamp(opt.threads > 0 ? opt.threads : cap, 1, cap);
  std::atomic<int> done{0};
  std::mutex m;
  std::condition_variable cv;
  bool finished = false;
  std::exception_ptr error;
  // The calling thread only watches: n workers must be allowed besides it.
  tbb::global_control workers(tbb::global_control::max_allowed_parallelism, size_t(n) + 1);
  tbb::task_arena arena(n, 0);
  arena.enqueue([&] {
    try {
      tbb::parallel_for(
          tbb::blocked_range<int>(0, count, 1),
          [&](const tbb::blocked_range<int>& r) {
            for (int i = r.begin(); i < r.end(); ++i) {
              if (!stop) body(i);
              ++done;
            }
          },
          tbb::simple_partitioner());
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(m);
    finished = true;
    cv.notify_all();
  });
  for (;;) {
    // Once every item is done there is nothing left to cancel: a stop asked for then would throw
    // away finished work, and whether it came would depend on when the watcher woke.
    const int d = done;
    if (d < count && !stop && opt.progress && !opt.progress("render", double(d) / count)) stop = true;
    std::unique_lock<std::mutex> lock(m);
    if (cv.wait_for(lock, std::chrono::milliseconds(pollMs), [&] { return finished; })) break;
  }
  if (error) std::rethrow_exception(error);
  if (stop) throw Cancelled{};
}

Context makeContext(const RenderSpec& spec, const MajorantGrid& grid) {
  Context C{spec,
            Camera(spec.camera),
            Medium(grid, spec.fibers),
            {},
            spec.ground.enabled,
            float(spec.ground.heightMm),
            spec.ground.albedo,
            spec.integrator.maxDepth,
            spec.integrator.rrDepth};
  for (const LightSpec& l : spec.lights)
    if (l.type == LightSpec::Type::Sphere) C.spheres.push_back({l.position.cast<float>(), float(l.radius), l.color});
  return C;
}

// The reference radiance of the shadow-ray roulette (nextEvent), from a pilot of kPilotSpp
// samples at every kPilotStride-th pixel across and down, traced with every light sample's
// shadow ray on random streams of their own. A light sample of contribution c (root mean
// square over the channels) before its transmittance T, traced with probability p, adds
// c^2 E[T^2] (1/p - 1) to a sample's variance V (mean over the channels) and saves (1 - p)
// of a shadow ray's cost k out of a sample's cost t. The product t V, which equal error
// costs time in proportion to, is least where its derivative in p vanishes,
// k V = t c^2 E[T^2] / p^2, at p = c sqrt(t E[T^2] / (k V)): the reference is
// sqrt(k V / (t E[T^2])). V is the pilot's per-sample variance (mean over pixels and
// channels), k and t are counted in medium lookups (what dominates the profile,
// docs/PERFORMANCE.md), and k and E[T^2] are taken over the pilot's shadow rays that cross
// the medium's box (the only ones played). A stride of 4 and 4 samples cost 1/4 of a sample
// per pixel. The pilot is the same for any thread count, so the render is too.
constexpr int kPilotStride = 4, kPilotSpp = 4;
float shadowReference(const RenderSpec& spec, const Context& C, const FiberVolume& volume, const RenderOptions& opt) {
  const int W = spec.camera.width, H = spec.camera.height;
  const int nx = (W + kPilotStride - 1) / kPilotStride, ny = (H + kPilotStride - 1) / kPilotStride;
  struct Row {
    ShadowTally shadows;
    uint64_t lookups = 0, paths = 0;
    double variance = 0;  // sum over the row's pixels of the per-sample variance, channel mean
  };
  std::vector<Row> rows(ny);
  tbb::enumerable_thread_specific<std::unique_ptr<FiberVolume::Sampler>> samplers;
  std::atomic<bool> stop{false};
  // The pilot is the render's first part: it reports the render at 0 (its own share is too
  // small to move the bar), so that a stop asked meanwhile is heard.
  RenderOptions pilotOptions = opt;
  if (opt.progress) pilotOptions.progress = [&](const std::string& stage, double) { return opt.progress(stage, 0.0); };
  parallelItems(
      pilotOptions, ny,
      [&](int j) {
        std::unique_ptr<FiberVolume::Sampler>& vol = samplers.local();
        if (!vol) vol = std::make_unique<FiberVolume::Sampler>(volume);
        Row& row = rows[j];
        tShadowTally = &row.shadows;
        const uint64_t lookups0 = tLookups;
        uint64_t events = 0;
        const int y = std::min(H - 1, j * kPilotStride + kPilotStride / 2);
        for (int i = 0; i < nx; ++i) {
          const int x = std::min(W - 1, i * kPilotStride + kPilotStride / 2);
          Rng rng(spec.integrator.seed, uint64_t(W) * H + uint64_t(j) * nx + i);
          PixelSum p;
          for (int s = 0; s < kPilotSpp; ++s)
            p.add(tracePath(C, vol.get(), C.camera.generate(x + rng.uniformF(), y + rng.uniformF()), rng, events));
          row.paths += uint64_t(p.n);
          if (p.n > 1) row.variance += p.sampleVariance().mean();
        }
        row.lookups = tLookups - lookups0;  // the render counts its own lookups from where these end
        tShadowTally = nullptr;
      },
      stop, 100);
  ShadowTally shadows;
  uint64_t lookups = 0, paths = 0;
  double variance = 0;
  for (const Row& r : rows) {
    shadows.rays += r.shadows.rays;
    shadows.lookups += r.shadows.lookups;
    shadows.t2 += r.shadows.t2;
    lookups += r.lookups;
    paths += r.paths;
    variance += r.variance;
  }
  if (paths == 0 || shadows.rays == 0 || shadows.lookups == 0 || shadows.t2 <= 0) return 0;
  const double V = variance / (double(nx) * ny), t = double(lookups) / double(paths);
  const double k = double(shadows.lookups) / double(shadows.rays), t2 = shadows.t2 / double(shadows.rays);
  return float(std::sqrt(k * V / (t * t2)));
}

Film renderWith(const RenderSpec& spec, const Context& C, const FiberVolume* volume, const RenderOptions& opt, RenderStats* stats) {
  auto start = std::chrono::steady_clock::now();

  const int W = spec.camera.width, H = spec.camera.height;
  const int spp = opt.spp > 0 ? opt.spp : spec.integrator.spp;
  Film film;
  film.width = W;
  film.height = H;
  film.pixels.assign(size_t(W) * H, Rgb::Zero());
  Film* variance = opt.variance;
  if (variance) {
    variance->width = W;
    variance->height = H;
    variance->pixels.assign(size_t(W) * H, Rgb::Zero());
  }

  // Tiles handed out one at a time; each pixel has its own random stream, so the result does
  // not depend on which thread renders it, nor on how many there are.
  constexpr int kTile = 16;
  const int tilesX = (W + kTile - 1) / kTile, tilesY = (H + kTile - 1) / kTile, tiles = tilesX * tilesY;
  std::atomic<bool> stop{false};
  // What each thread keeps between tiles: its grid accessors, its sample buffers and its counts.
  struct ThreadState {
    std::optional<FiberVolume::Sampler> vol;
    SurfaceBatch batch;
    std::vector<Rgb> samples, values;
    uint64_t events = 0, nonFinite = 0, lookups = 0, steps = 0;
    double realShare = 0;
  };
  tbb::enumerable_thread_specific<std::unique_ptr<ThreadState>> threadStates;
  // A pixel's mean over its n finite samples, and the variance of that mean: the unbiased
  // sample variance over n, divided by n. A non-finite sample is left out of both sum and
  // count (dividing by spp instead would darken the pixel by the fraction left out), and
  // counted; a pixel with no finite sample stays black.
  auto renderTile = [&](int tile) {
    std::unique_ptr<ThreadState>& st = threadStates.local();
    if (!st) {
      st = std::make_unique<ThreadState>();
      if (volume) st->vol.emplace(*volume);
    }
    FiberVolume::Sampler* vol = st->vol ? &*st->vol : nullptr;
    const uint64_t lookups0 = tLookups, steps0 = tSteps;
    const double share0 = tRealShare;
    auto store = [&](int x, int y, const PixelSum& p) {
      const int n = p.n;
      st->nonFinite += uint64_t(spp - n);
      if (n == 0) return;
      const Eigen::Array3d mean = p.sum / n;
      film.at(x, y) = mean.cast<float>();
      if (variance && n > 1) variance->at(x, y) = (p.sampleVariance() / n).cast<float>();
    };
    const int x0 = (tile % tilesX) * kTile, y0 = (tile / tilesX) * kTile;
    if (!C.surfaces.empty()) {
      // The tile's samples are traced first and the BTF queries they reach decoded in
      // batches of whole pixels (about kBatch queries), then each pixel's mean is formed as
      // below. A tile's batches are the same for any thread count.
      constexpr int kBatch = 16384;
      const int group = std::max(1, kBatch / spp);
      std::vector<std::pair<int, int>> pixels;
      for (int y = y0; y < std::min(y0 + kTile, H); ++y)
        for (int x = x0; x < std::min(x0 + kTile, W); ++x) pixels.push_back({x, y});
      std::vector<Rgb>& samples = st->samples;
      for (size_t g0 = 0; g0 < pixels.size() && !stop; g0 += group) {
        const size_t n = std::min(pixels.size() - g0, size_t(group));
        samples.assign(n * spp, Rgb::Zero());
        st->batch.clear(C.surfaces.size());
        for (size_t i = 0; i < n; ++i) {
          const auto [x, y] = pixels[g0 + i];
          Rng rng(spec.integrator.seed, uint64_t(y) * W + x);
          for (int s = 0; s < spp; ++s) {
            Ray r = C.camera.generate(x + rng.uniformF(), y + rng.uniformF());
            samples[i * spp + s] = tracePath(C, vol, r, rng, st->events, nullptr, &st->batch, uint32_t(i * spp + s));
          }
        }
        for (size_t k = 0; k < C.surfaces.size(); ++k) {
          const SurfaceBatch::Queue& q = st->batch.queues[k];
          if (q.queries.empty()) continue;
          C.surfaces[k]->evaluate(q.queries, st->values);
          for (size_t i = 0; i < q.queries.size(); ++i) samples[q.samples[i]] += q.weights[i] * st->values[i];
        }
        for (size_t i = 0; i < n; ++i) {
          const auto [x, y] = pixels[g0 + i];
          PixelSum p;
          for (int s = 0; s < spp; ++s) p.add(samples[i * spp + s]);
          store(x, y, p);
        }
      }
    } else {
      for (int y = y0; y < std::min(y0 + kTile, H); ++y)
        for (int x = x0; x < std::min(x0 + kTile, W); ++x) {
          Rng rng(spec.integrator.seed, uint64_t(y) * W + x);
          PixelSum p;
          for (int s = 0; s < spp; ++s) {
            if ((s & 63) == 63 && stop) break;  // cancelled: the image is discarded
            Ray r = C.camera.generate(x + rng.uniformF(), y + rng.uniformF());
            p.add(tracePath(C, vol, r, rng, st->events));
          }
          store(x, y, p);
        }
    }
    st->lookups += tLookups - lookups0;
    st->steps += tSteps - steps0;
    st->realShare += tRealShare - share0;
  };
  parallelItems(opt, tiles, renderTile, stop, 100);
  uint64_t events = 0, nonFinite = 0, lookups = 0, steps = 0;
  double realShare = 0;
  for (const std::unique_ptr<ThreadState>& st : threadStates)
    if (st) {
      events += st->events;
      nonFinite += st->nonFinite;
      lookups += st->lookups;
      steps += st->steps;
      realShare += st->realShare;
    }
  if (opt.progress) opt.progress("render", 1.0);
  if (stats) {
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    stats->paths = uint64_t(W) * H * spp;
    stats->scatterEvents = events;
    stats->nonFinite = nonFinite;
    stats->mediumLookups = lookups;
    stats->majorantSteps = steps;
    stats->realCollisionShare = lookups > 0 ? realShare / double(lookups) : 0;
  }
  return film;
}

}  // namespace

Film renderScene(const RenderSpec& spec, const FiberVolume& volume, const RenderOptions& opt, RenderStats* stats,
                 const std::vector<const BtfSurface*>& surfaces) {
  const MajorantGrid grid = volume.majorants(majorantBlock(volume, opt.blockVoxels));
  Context C = makeContext(spec, grid);
  for (const BtfSurface* s : surfaces) {
    if (!s || !s->evaluate) throw std::invalid_argument("renderScene: a surface has no BTF");
    C.surfaces.push_back(s);
  }
  const auto start = std::chrono::steady_clock::now();
  if (opt.shadowRoulette && C.surfaces.empty()) C.shadowReference = shadowReference(spec, C, volume, opt);
  const double pilotSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Film film = renderWith(spec, C, &volume, opt, stats);
  if (stats) {
    stats->seconds += pilotSeconds;  // the render's time includes its pilot's
    stats->shadowReference = C.shadowReference;
  }
  return film;
}

int BtfSurface::texelAt(double x, double y) const {
  const double u = x - tileOrigin.x(), v = y - tileOrigin.y();
  const double w = nx * texelX, h = ny * texelY;
  const int col = std::clamp(int(std::floor((u - w * std::floor(u / w)) / texelX)), 0, nx - 1);
  const int rowUp = std::clamp(int(std::floor((v - h * std::floor(v / h)) / texelY)), 0, ny - 1);
  return (ny - 1 - rowUp) * nx + col;
}

Film renderSurfaces(const RenderSpec& spec, const std::vector<const BtfSurface*>& surfaces, const RenderOptions& opt,
                    RenderStats* stats) {
  MajorantGrid none;
  none.origin.setZero();
  Context C = makeContext(spec, none);
  for (const BtfSurface* s : surfaces) {
    if (!s || !s->evaluate) throw std::invalid_argument("renderSurfaces: a surface has no BTF");
    C.surfaces.push_back(s);
  }
  return renderWith(spec, C, nullptr, opt, stats);
}

Film renderCurves(const RenderSpec& spec, const FiberCurves& curves, const RenderOptions& opt, RenderStats* stats) {
  MajorantGrid none;
  none.origin.setZero();
  Context C = makeContext(spec, none);
  C.curves = &curves;
  C.fiberBrdf = RoughSpecular(float(spec.fibers.roughness));
  return renderWith(spec, C, nullptr, opt, stats);
}

std::vector<Rgb> renderBtfView(const RenderSpec& spec, const FiberVolume& volume, const BtfView& view, const RenderOptions& opt,
                               std::vector<Rgb>* variance, RenderStats* stats) {
  auto start = std::chrono::steady_clock::now();
  for (const LightSpec& l : spec.lights)
    if (l.type != LightSpec::Type::Sun) throw std::invalid_argument("renderBtfView: every light must be a sun");
  const MajorantGrid grid = volume.majorants(majorantBlock(volume, opt.blockVoxels));
  const Context C = makeContext(spec, grid);
  const int nl = int(spec.lights.size()), nx = view.nx, ny = view.ny;
  const int spp = opt.spp > 0 ? opt.spp : spec.integrator.spp;
  const size_t plane = size_t(nx) * ny;
  std::vector<Rgb> out(plane * nl, Rgb::Zero());
  if (variance) variance->assign(plane * nl, Rgb::Zero());
  const Vec3 d = -view.direction.normalized().cast<float>();
  // Rays start above the view's height and above all of the medium (long hairs can reach
  // beyond any height the view names).
  const double mediumTop = grid.maxDensity.empty() ? view.zStart : grid.origin.z() + grid.cellSize * grid.dims.z();
  const float tBack = float((std::max(view.zStart, mediumTop) + 1e-3) / view.direction.normalized().z());

  std::atomic<bool> stop{false};
  struct ThreadState {
    FiberVolume::Sampler vol;
    uint64_t events = 0, nonFinite = 0;
    std::vector<Rgb> perSun;
    std::vector<Eigen::Array3d> sum, sum2;
    ThreadState(const FiberVolume& v, int lights) : vol(v), perSun(lights), sum(lights), sum2(lights) {}
  };
  tbb::enumerable_thread_specific<std::unique_ptr<ThreadState>> threadStates;
  auto renderRow = [&](int y) {
    std::unique_ptr<ThreadState>& st = threadStates.local();
    if (!st) st = std::make_unique<ThreadState>(volume, nl);
    std::vector<Rgb>& perSun = st->perSun;
    std::vector<Eigen::Array3d>&sum = st->sum, &sum2 = st->sum2;
    for (int x = 0; x < nx; ++x) {
      const size_t texel = size_t(y) * nx + x;
      Rng rng(spec.integrator.seed, view.stream + texel);
      std::fill(sum.begin(), sum.end(), Eigen::Array3d::Zero());
      std::fill(sum2.begin(), sum2.end(), Eigen::Array3d::Zero());
      int valid = 0;
      for (int s = 0; s < spp && !stop; ++s) {
        // A point of the texel on the plane z = 0, and the ray through it from above.
        const float u = float(view.origin.x() + (x + rng.uniformF()) * view.texelX);
        const float v = float(view.origin.y() + (ny - y - rng.uniformF()) * view.texelY);
        const Vec3 p(u, v, 0.f);
        std::fill(perSun.begin(), perSun.end(), Rgb::Zero());
        tracePath(C, &st->vol, Ray{p - tBack * d, d}, rng, st->events, perSun.data());
        bool finite = true;
        for (const Rgb& c : perSun) finite = finite && c.allFinite();
        if (!finite) {
          ++st->nonFinite;
          continue;
        }
        ++valid;
        for (int l = 0; l < nl; ++l) {
          const Eigen::Array3d c = perSun[l].cast<double>();
          sum[l] += c;
          sum2[l] += c.square();
        }
      }
      for (int l = 0; l < nl && valid > 0; ++l) {
        const Eigen::Array3d mean = sum[l] / valid;
        out[l * plane + texel] = mean.cast<float>();
        if (variance && valid > 1)
          (*variance)[l * plane + texel] =
              ((sum2[l] / valid - mean.square()).max(0.0) * (double(valid) / (valid - 1)) / valid).cast<float>();
      }
    }
  };
  parallelItems(opt, ny, renderRow, stop, 20);
  uint64_t events = 0, nonFinite = 0;
  for (const std::unique_ptr<ThreadState>& st : threadStates)
    if (st) {
      events += st->events;
      nonFinite += st->nonFinite;
    }
  if (stats) {
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    stats->paths = uint64_t(plane) * spp;
    stats->scatterEvents = events;
    stats->nonFinite = nonFinite;
  }
  return out;
}

}  // namespace knit
