#include "volume/fiber_volume.h"

#include <openvdb/openvdb.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

namespace knit {
namespace {

std::once_flag vdbInit;
void initVdb() { std::call_once(vdbInit, [] { openvdb::initialize(); }); }

constexpr int kBlock = 8;  // accumulation block side, voxels

/// Per-voxel accumulator: volume and the six entries of the direction tensor.
struct Accum {
  float volume = 0;
  float t[6] = {0, 0, 0, 0, 0, 0};  // xx yy zz xy xz yz
};
struct Block {
  Accum v[kBlock * kBlock * kBlock];
};
/// Volume-weighted albedo sums, kept only once fibers with their own albedo were added.
struct ColorBlock {
  float c[kBlock * kBlock * kBlock][3] = {};
};

/// A unit vector in 32 bits: the octahedral map (Cigolle et al. 2014, "A Survey of Efficient
/// Representations for Independent Unit Vectors", Sec. 3.1) with 16 bits per coordinate, an
/// angular error below 1e-4 rad. The fiber direction is kept so in memory, a third of a Vec3s,
/// and written to .vdb files as the Vec3s grid "orientation".
// The octahedron's lower half folded onto the square's corners and back (its own inverse).
void octahedralFold(float& px, float& py) {
  const float qx = (1 - std::abs(py)) * (px >= 0 ? 1.f : -1.f), qy = (1 - std::abs(px)) * (py >= 0 ? 1.f : -1.f);
  px = qx;
  py = qy;
}

int32_t packDirection(const Eigen::Vector3f& v) {
  const float l1 = std::abs(v.x()) + std::abs(v.y()) + std::abs(v.z());
  float px = v.x() / l1, py = v.y() / l1;
  if (v.z() < 0) octahedralFold(px, py);
  const auto q = [](float c) { return int32_t(std::lround(std::clamp(c, -1.f, 1.f) * 32767.f)); };
  return int32_t((uint32_t(uint16_t(int16_t(q(px)))) << 16) | uint32_t(uint16_t(int16_t(q(py)))));
}

Eigen::Vector3f unpackDirection(int32_t packed) {
  const float px = float(int16_t(uint16_t(uint32_t(packed) >> 16))) / 32767.f, py = float(int16_t(uint16_t(uint32_t(packed) & 0xFFFF))) / 32767.f;
  Eigen::Vector3f v(px, py, 1 - std::abs(px) - std::abs(py));
  if (v.z() < 0) octahedralFold(v.x(), v.y());
  return v.normalized();
}

int64_t floorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

uint64_t blockKey(int64_t bx, int64_t by, int64_t bz) {
  auto u = [](int64_t x) { return uint64_t(x + (1 << 20)) & 0x1FFFFF; };
  return (u(bx) << 42) | (u(by) << 21) | u(bz);
}

/// The density and orientation leaves of the grids by leaf position: a dense array over the
/// leaves' bounding box, each entry pointing into the two grids' 8^3 value buffers (no copy).
/// A point lookup is then one array index instead of two walks down OpenVDB's tree (root,
/// two internal levels, leaf), the part of a lookup the accessors' leaf cache misses whenever
/// a ray enters another leaf; it returns exactly the value the accessors return. Tiles (constant
/// 8^3 regions and larger, only in grids read from files) point at a buffer of their value.
struct LeafTable {
  struct Slot {
    const float* density = nullptr;
    const int32_t* orientation = nullptr;
  };
  static constexpr int kLog = 3;  // OpenVDB's leaf: 8^3 voxels, x slowest
  openvdb::Coord lo;              // leaf position (index >> 3) of the table's first entry
  int nx = 0, ny = 0, nz = 0;
  std::vector<Slot> slots;        // x fastest
  std::vector<std::unique_ptr<float[]>> tileDensity;
  std::vector<std::unique_ptr<int32_t[]>> tileOrientation;
  std::unique_ptr<int32_t[]> zeroOrientation;

  Slot* at(const openvdb::Coord& leaf) {
    const int x = leaf.x() - lo.x(), y = leaf.y() - lo.y(), z = leaf.z() - lo.z();
    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) return nullptr;
    return &slots[(size_t(z) * ny + y) * nx + x];
  }
};

/// The table for these grids, or none where it would cost more than a quarter of the leaves'
/// own memory (an entry is 16 bytes, a leaf of both grids about 4.4 KiB: at most 64 entries a
/// leaf of data, a bounding box at least 1/64 full); the accessors serve such sparse grids.
template <class DensityGrid, class OrientationGrid>
std::unique_ptr<LeafTable> buildLeafTable(const DensityGrid& density, const OrientationGrid& orientation) {
  using Coord = openvdb::Coord;
  // The table reads what lies outside the leaves and tiles as 0: the grids' background.
  if (density.background() != 0 || orientation.background() != 0) return nullptr;
  auto t = std::make_unique<LeafTable>();
  const auto& dt = density.tree();
  const auto& ot = orientation.tree();
  openvdb::CoordBBox box;  // in voxels: the leaves' and the tiles' bounds, of both grids
  for (auto it = dt.cbeginLeaf(); it; ++it) box.expand(it->getNodeBoundingBox());
  for (auto it = ot.cbeginLeaf(); it; ++it) box.expand(it->getNodeBoundingBox());
  // The tiles (not the leaves' voxels) whose value is not the background 0.
  auto tilesOf = [](const auto& tree) {
    std::vector<std::pair<openvdb::CoordBBox, typename std::decay_t<decltype(tree)>::ValueType>> tiles;
    auto it = tree.cbeginValueAll();
    it.setMaxDepth(decltype(it)::LEAF_DEPTH - 1);
    for (; it; ++it)
      if (*it != 0) tiles.emplace_back(it.getBoundingBox(), *it);
    return tiles;
  };
  const auto dTiles = tilesOf(dt);
  const auto oTiles = tilesOf(ot);
  for (const auto& [b, v] : dTiles) box.expand(b);
  for (const auto& [b, v] : oTiles) box.expand(b);
  if (box.empty()) return t;  // an empty medium: every lookup is 0
  t->lo = Coord(box.min().x() >> LeafTable::kLog, box.min().y() >> LeafTable::kLog, box.min().z() >> LeafTable::kLog);
  const Coord hi(box.max().x() >> LeafTable::kLog, box.max().y() >> LeafTable::kLog, box.max().z() >> LeafTable::kLog);
  const double entries = double(hi.x() - t->lo.x() + 1) * (hi.y() - t->lo.y() + 1) * (hi.z() - t->lo.z() + 1);
  // Leaves of data: the grids' leaves and the tiles' regions in leaves.
  double leaves = double(dt.leafCount() + ot.leafCount()) / 2 + 1;
  for (const auto& [b, v] : dTiles) leaves += double(b.volume()) / 512;
  if (entries > 64 * leaves + 4096) return nullptr;
  t->nx = hi.x() - t->lo.x() + 1;
  t->ny = hi.y() - t->lo.y() + 1;
  t->nz = hi.z() - t->lo.z() + 1;
  t->slots.resize(size_t(entries));
  constexpr int n = 1 << (3 * LeafTable::kLog);
  // Tiles first (a leaf inside a tile's region replaces it: the tree has one or the other).
  auto eachLeafOf = [&](const openvdb::CoordBBox& b, auto&& fn) {
    for (int z = b.min().z() >> 3; z <= b.max().z() >> 3; ++z)
      for (int y = b.min().y() >> 3; y <= b.max().y() >> 3; ++y)
        for (int x = b.min().x() >> 3; x <= b.max().x() >> 3; ++x)
          if (LeafTable::Slot* s = t->at(Coord(x, y, z))) fn(*s);
  };
  for (const auto& [b, v] : dTiles) {
    t->tileDensity.emplace_back(new float[n]);
    std::fill_n(t->tileDensity.back().get(), n, v);
    const float* buf = t->tileDensity.back().get();
    eachLeafOf(b, [&](LeafTable::Slot& s) { s.density = buf; });
  }
  for (const auto& [b, v] : oTiles) {
    t->tileOrientation.emplace_back(new int32_t[n]);
    std::fill_n(t->tileOrientation.back().get(), n, v);
    const int32_t* buf = t->tileOrientation.back().get();
    eachLeafOf(b, [&](LeafTable::Slot& s) { s.orientation = buf; });
  }
  for (auto it = dt.cbeginLeaf(); it; ++it) t->at(it->origin() >> LeafTable::kLog)->density = it->buffer().data();
  for (auto it = ot.cbeginLeaf(); it; ++it) t->at(it->origin() >> LeafTable::kLog)->orientation = it->buffer().data();
  // Where density has a value and orientation none, the orientation grid's background (0).
  t->zeroOrientation.reset(new int32_t[n]());
  for (auto& s : t->slots)
    if (s.density && !s.orientation) s.orientation = t->zeroOrientation.get();
  return t;
}

}  // namespace

struct FiberVolume::Impl {
  std::unordered_map<uint64_t, std::unique_ptr<Block>> blocks;
  std::vector<std::pair<uint64_t, openvdb::Coord>> blockOrder;  // insertion order
  uint64_t lastKey = ~0ull;
  Block* last = nullptr;
  openvdb::FloatGrid::Ptr density;
  openvdb::Int32Grid::Ptr orientation;  // packDirection; background 0 (never read where density is 0)
  openvdb::Vec3SGrid::Ptr tensorDiag, tensorOff;  // only where fibers of several directions meet
  std::unordered_map<uint64_t, std::unique_ptr<ColorBlock>> colors;  // same keys as blocks
  openvdb::Vec3SGrid::Ptr albedo;  // only when fibers carried an albedo
  bool colored = false;
  uint64_t lastColorKey = ~0ull;
  ColorBlock* lastColor = nullptr;
  std::unordered_set<uint64_t> finalized;  // blocks whose voxels are final (finalizeUnreached)
  bool finished = false;                   // finalize() was called
  bool added = false;                      // fibers were added
  size_t peakOpen = 0;
  // The renderer's point lookups: built on the first Sampler, once the grids are final.
  std::once_flag leafTableOnce;
  std::unique_ptr<LeafTable> leafTable;

  void makeGrids(double voxelSize);
  // Builds the grids' voxels of every open block for which keep(origin) is false, frees its
  // accumulator and marks it finalized.
  template <class Keep>
  void finalizeBlocks(double voxelSize, bool keepTensors, Keep&& keep);

  Accum& voxel(int64_t i, int64_t j, int64_t k) {
    int64_t bx = floorDiv(i, kBlock), by = floorDiv(j, kBlock), bz = floorDiv(k, kBlock);
    uint64_t key = blockKey(bx, by, bz);
    if (key != lastKey) {
      auto it = blocks.find(key);
      if (it == blocks.end()) {
        if (finalized.count(key))
          throw std::logic_error("FiberVolume: fibers added into a block already finalized (a reach box of finalizeUnreached was too small)");
        it = blocks.emplace(key, std::make_unique<Block>()).first;
        blockOrder.emplace_back(key, openvdb::Coord(int(bx * kBlock), int(by * kBlock), int(bz * kBlock)));
        peakOpen = std::max(peakOpen, blocks.size());
      }
      lastKey = key;
      last = it->second.get();
    }
    int lx = int(i - bx * kBlock), ly = int(j - by * kBlock), lz = int(k - bz * kBlock);
    return last->v[(lz * kBlock + ly) * kBlock + lx];
  }
};

FiberVolume::FiberVolume(double voxelSizeMm, bool keepTensors)
    : voxelSize_(voxelSizeMm), keepTensors_(keepTensors), impl_(std::make_unique<Impl>()) {
  if (!(voxelSizeMm > 0)) throw std::invalid_argument("voxel size must be positive");
  initVdb();
}
FiberVolume::~FiberVolume() = default;
FiberVolume::FiberVolume(FiberVolume&&) noexcept = default;
FiberVolume& FiberVolume::operator=(FiberVolume&&) noexcept = default;

void FiberVolume::addFibers(const FiberSet& fibers) {
  addFibers(fibers, Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity()),
            Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity()));
}

void FiberVolume::addFibers(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
                            const Eigen::Vector3f& albedo) {
  if (!impl_->colored && impl_->added)
    throw std::logic_error("FiberVolume: fibers with an albedo after fibers without one");
  impl_->colored = true;
  addFibersImpl(fibers, lo, hi, &albedo);
}

void FiberVolume::addFibers(const FiberSet& fibers, const Eigen::Vector3f& clipLo, const Eigen::Vector3f& clipHi) {
  if (impl_->colored) throw std::logic_error("FiberVolume: fibers without an albedo after fibers with one");
  addFibersImpl(fibers, clipLo, clipHi, nullptr);
}

void FiberVolume::addFibersImpl(const FiberSet& fibers, const Eigen::Vector3f& clipLo, const Eigen::Vector3f& clipHi,
                                const Eigen::Vector3f* albedo) {
  if (impl_->finished) throw std::logic_error("FiberVolume::addFibers after finalize");
  impl_->added = true;
  const double inv = 1.0 / voxelSize_;
  const Eigen::Vector3d lo = clipLo.cast<double>() * inv, hi = clipHi.cast<double>() * inv;
  for (const Fiber& f : fibers) {
    const double area = f.crossSectionArea();
    for (size_t s = 1; s < f.points.size(); ++s) {
      Eigen::Vector3d a = f.points[s - 1].cast<double>() * inv, b = f.points[s].cast<double>() * inv;
      Eigen::Vector3d d = b - a;
      double lenIdx = d.norm();
      if (lenIdx <= 0) continue;
      Eigen::Vector3d t = d / lenIdx;
      const double segVolume = lenIdx * voxelSize_ * area;
      const int steps = std::max(1, int(std::ceil(lenIdx)));
      const double w = segVolume / steps;
      const float tw[6] = {float(t.x() * t.x()), float(t.y() * t.y()), float(t.z() * t.z()),
                           float(t.x() * t.y()), float(t.x() * t.z()), float(t.y() * t.z())};
      for (int k = 0; k < steps; ++k) {
        // Midpoint of the step, in index space; trilinear weights onto its 8 voxels.
        Eigen::Vector3d p = a + d * ((k + 0.5) / steps);
        if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) continue;
        int64_t i0 = int64_t(std::floor(p.x())), j0 = int64_t(std::floor(p.y())), k0 = int64_t(std::floor(p.z()));
        double fx = p.x() - i0, fy = p.y() - j0, fz = p.z() - k0;
        for (int c = 0; c < 8; ++c) {
          double wc = ((c & 1) ? fx : 1 - fx) * ((c & 2) ? fy : 1 - fy) * ((c & 4) ? fz : 1 - fz) * w;
          if (wc <= 0) continue;
          Accum& acc = impl_->voxel(i0 + (c & 1), j0 + ((c >> 1) & 1), k0 + ((c >> 2) & 1));
          acc.volume += float(wc);
          for (int q = 0; q < 6; ++q) acc.t[q] += float(wc) * tw[q];
          if (albedo) {
            if (impl_->lastColorKey != impl_->lastKey) {
              auto& cb = impl_->colors[impl_->lastKey];
              if (!cb) cb = std::make_unique<ColorBlock>();
              impl_->lastColor = cb.get();
              impl_->lastColorKey = impl_->lastKey;
            }
            float* col = impl_->lastColor->c[&acc - impl_->last->v];
            for (int q = 0; q < 3; ++q) col[q] += float(wc) * (*albedo)[q];
          }
        }
      }
    }
  }
}

int FiberVolume::blockSide() { return kBlock; }

size_t FiberVolume::touchedBlocks(const FiberSet& fibers, double voxelSizeMm) {
  // The steps and trilinear corners of addFibersImpl, keyed by block.
  const double inv = 1.0 / voxelSizeMm;
  std::unordered_set<uint64_t> keys;
  for (const Fiber& f : fibers)
    for (size_t s = 1; s < f.points.size(); ++s) {
      const Eigen::Vector3d a = f.points[s - 1].cast<double>() * inv, d = f.points[s].cast<double>() * inv - a;
      const double lenIdx = d.norm();
      if (!(lenIdx > 0)) continue;
      const int steps = std::max(1, int(std::ceil(lenIdx)));
      for (int k = 0; k < steps; ++k) {
        const Eigen::Vector3d p = a + d * ((k + 0.5) / steps);
        const int64_t i0 = int64_t(std::floor(p.x())), j0 = int64_t(std::floor(p.y())), k0 = int64_t(std::floor(p.z()));
        for (int c = 0; c < 8; ++c)
          keys.insert(blockKey(floorDiv(i0 + (c & 1), kBlock), floorDiv(j0 + ((c >> 1) & 1), kBlock),
                               floorDiv(k0 + ((c >> 2) & 1), kBlock)));
      }
    }
  return keys.size();
}

double FiberVolume::accumulatorBytesPerBlock(bool albedo) {
  // The block, its hash-map node (about 64 bytes) and its insertion-order entry (16 bytes,
  // doubled for the vector's growth).
  double b = sizeof(Block) + 64 + 40;
  if (albedo) b += sizeof(ColorBlock) + 64;
  return b;
}

double FiberVolume::gridBytesPerBlock(bool albedo, bool tensors) {
  constexpr double voxels = kBlock * kBlock * kBlock;
  // The leaves of the density (float) and orientation (packed direction, int32) grids, each
  // with its value mask (64 bytes) and node overhead (about 100 bytes); the albedo and tensor
  // grids where kept; the block's key in the set of finalized blocks (about 32 bytes).
  double b = 2 * (voxels * 4 + 164) + 32;
  if (albedo) b += voxels * 12 + 164;
  if (tensors) b += 2 * (voxels * 12 + 164);
  return b;
}

void FiberVolume::Impl::makeGrids(double voxelSize) {
  if (density) return;
  auto xform = openvdb::math::Transform::createLinearTransform(voxelSize);
  density = openvdb::FloatGrid::create(0.0f);
  density->setTransform(xform);
  density->setName("density");
  density->setGridClass(openvdb::GRID_FOG_VOLUME);
  orientation = openvdb::Int32Grid::create(0);
  orientation->setTransform(xform->copy());
  orientation->setName("orientation");
  auto makeVec3Grid = [&](const char* name) {
    auto g = openvdb::Vec3SGrid::create(openvdb::Vec3s(0, 0, 0));
    g->setTransform(xform->copy());
    g->setName(name);
    return g;
  };
  tensorDiag = makeVec3Grid("direction_tensor_diag");
  tensorOff = makeVec3Grid("direction_tensor_offdiag");
  if (colored) {
    albedo = makeVec3Grid("albedo");
    albedo->setVectorType(openvdb::VEC_INVARIANT);
  }
}

template <class Keep>
void FiberVolume::Impl::finalizeBlocks(double voxelSize, bool keepTensors, Keep&& keep) {
  makeGrids(voxelSize);
  auto dAcc = density->getAccessor();
  auto oAcc = orientation->getAccessor();
  auto tdAcc = tensorDiag->getAccessor();
  auto toAcc = tensorOff->getAccessor();
  const float invVoxelVolume = float(1.0 / (voxelSize * voxelSize * voxelSize));
  size_t kept = 0;
  for (size_t b = 0; b < blockOrder.size(); ++b) {
    const auto [key, origin] = blockOrder[b];
    if (keep(origin)) {
      blockOrder[kept++] = blockOrder[b];
      continue;
    }
    const auto blockIt = blocks.find(key);
    const Block& blk = *blockIt->second;
    const auto colorIt = colors.find(key);
    const ColorBlock* cblk = colorIt == colors.end() ? nullptr : colorIt->second.get();
    for (int z = 0; z < kBlock; ++z)
      for (int y = 0; y < kBlock; ++y)
        for (int x = 0; x < kBlock; ++x) {
          const Accum& a = blk.v[(z * kBlock + y) * kBlock + x];
          if (a.volume <= 0) continue;
          openvdb::Coord ijk = origin.offsetBy(x, y, z);
          dAcc.setValue(ijk, a.volume * invVoxelVolume);
          // Dominant direction: principal eigenvector of the structure tensor.
          Eigen::Matrix3f T;
          T << a.t[0], a.t[3], a.t[4], a.t[3], a.t[1], a.t[5], a.t[4], a.t[5], a.t[2];
          T /= a.volume;
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es;
          es.computeDirect(T);
          Eigen::Vector3f e = es.eigenvectors().col(2).normalized();
          oAcc.setValue(ijk, packDirection(e));
          if (cblk) {
            // The volume-weighted mean albedo of the voxel's fibers.
            const float* col = cblk->c[(z * kBlock + y) * kBlock + x];
            albedo->tree().setValue(ijk, openvdb::Vec3s(col[0] / a.volume, col[1] / a.volume, col[2] / a.volume));
          }
          if (keepTensors && es.eigenvalues()(1) > 0.1f * es.eigenvalues()(2)) {
            tdAcc.setValue(ijk, openvdb::Vec3s(T(0, 0), T(1, 1), T(2, 2)));
            toAcc.setValue(ijk, openvdb::Vec3s(T(0, 1), T(0, 2), T(1, 2)));
          }
        }
    blocks.erase(blockIt);
    if (colorIt != colors.end()) colors.erase(colorIt);
    finalized.insert(key);
  }
  blockOrder.resize(kept);
  // The cached block pointers may name freed blocks.
  last = nullptr;
  lastKey = ~0ull;
  lastColor = nullptr;
  lastColorKey = ~0ull;
}

void FiberVolume::finalize() {
  impl_->finalizeBlocks(voxelSize_, keepTensors_, [](const openvdb::Coord&) { return false; });
  impl_->blockOrder.shrink_to_fit();
  impl_->finalized = {};
  impl_->finished = true;
}

void FiberVolume::finalizeUnreached(const std::vector<Eigen::AlignedBox3f>& reach) {
  // A point at index-space position p splats onto voxels floor(p) and floor(p) + 1 on each
  // axis (addFibersImpl), and a step's midpoint lies on a segment between two of the fiber's
  // points, so inside any box that holds both: the voxels a box can reach.
  std::vector<openvdb::CoordBBox> voxels;
  const double inv = 1.0 / voxelSize_;
  for (const auto& box : reach) {
    if (box.isEmpty()) continue;
    auto lo = [&](float v) { return int(std::clamp(std::floor(double(v) * inv), -1e9, 1e9)); };
    auto hi = [&](float v) { return int(std::clamp(std::floor(double(v) * inv), -1e9, 1e9)) + 1; };
    voxels.emplace_back(openvdb::Coord(lo(box.min().x()), lo(box.min().y()), lo(box.min().z())),
                        openvdb::Coord(hi(box.max().x()), hi(box.max().y()), hi(box.max().z())));
  }
  impl_->finalizeBlocks(voxelSize_, keepTensors_, [&](const openvdb::Coord& origin) {
    const openvdb::CoordBBox block(origin, origin.offsetBy(kBlock - 1));
    for (const auto& v : voxels)
      if (v.hasOverlap(block)) return true;
    return false;
  });
}

size_t FiberVolume::openBlocks() const { return impl_->blocks.size(); }
size_t FiberVolume::peakOpenBlocks() const { return impl_->peakOpen; }

FiberVolume FiberVolume::uniformBox(double h, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float density,
                                    const Eigen::Vector3f& direction) {
  FiberVolume v(h);
  v.finalize();  // empty grids with the transform
  const Eigen::Vector3f d = direction.normalized();
  openvdb::CoordBBox box(openvdb::Coord(int(std::ceil(lo.x() / h)), int(std::ceil(lo.y() / h)), int(std::ceil(lo.z() / h))),
                         openvdb::Coord(int(std::floor(hi.x() / h)), int(std::floor(hi.y() / h)), int(std::floor(hi.z() / h))));
  v.impl_->density->denseFill(box, density, true);
  v.impl_->orientation->denseFill(box, packDirection(d), true);
  return v;
}

size_t FiberVolume::activeVoxelCount() const {
  return impl_->density ? impl_->density->activeVoxelCount() : 0;
}

size_t FiberVolume::mixedVoxelCount() const {
  return impl_->tensorDiag ? impl_->tensorDiag->activeVoxelCount() : 0;
}

size_t FiberVolume::memoryBytes() const {
  if (!impl_->density) return 0;
  size_t b = impl_->density->memUsage() + impl_->orientation->memUsage() + (impl_->albedo ? impl_->albedo->memUsage() : 0);
  if (impl_->tensorDiag) b += impl_->tensorDiag->memUsage() + impl_->tensorOff->memUsage();
  return b;
}

size_t FiberVolume::leafCount() const { return impl_->density ? impl_->density->tree().leafCount() : 0; }

bool FiberVolume::hasAlbedo() const { return impl_->colored; }

double FiberVolume::totalVolume() const {
  if (!impl_->density) return 0;
  double sum = 0;
  for (auto it = impl_->density->cbeginValueOn(); it; ++it) sum += double(*it) * it.getVoxelCount();
  return sum * voxelSize_ * voxelSize_ * voxelSize_;
}

void FiberVolume::worldBounds(Eigen::Vector3f& lo, Eigen::Vector3f& hi) const {
  lo.setConstant(1e30f);
  hi.setConstant(-1e30f);
  if (!impl_->density || impl_->density->activeVoxelCount() == 0) return;
  openvdb::CoordBBox bb = impl_->density->evalActiveVoxelBoundingBox();
  const float h = float(voxelSize_);
  lo = Eigen::Vector3f(bb.min().x() - 0.5f, bb.min().y() - 0.5f, bb.min().z() - 0.5f) * h;
  hi = Eigen::Vector3f(bb.max().x() + 0.5f, bb.max().y() + 0.5f, bb.max().z() + 0.5f) * h;
}

namespace {
// The majorant grid's first and last cells (in cells of `block` voxels) over these voxels.
void majorantCellBounds(const openvdb::CoordBBox& bb, int block, openvdb::Coord& b0, openvdb::Coord& b1) {
  auto bdiv = [&](int c) { return int(floorDiv(c, block)); };
  b0 = openvdb::Coord(bdiv(bb.min().x()), bdiv(bb.min().y()), bdiv(bb.min().z()));
  b1 = openvdb::Coord(bdiv(bb.max().x()), bdiv(bb.max().y()), bdiv(bb.max().z()));
}
}  // namespace

size_t FiberVolume::majorantCellCount(int block) const {
  if (!impl_->density || impl_->density->activeVoxelCount() == 0) return 0;
  openvdb::Coord b0, b1;
  majorantCellBounds(impl_->density->evalActiveVoxelBoundingBox(), block, b0, b1);
  return size_t(b1.x() - b0.x() + 1) * size_t(b1.y() - b0.y() + 1) * size_t(b1.z() - b0.z() + 1);
}

MajorantGrid FiberVolume::majorants(int block) const {
  MajorantGrid m;
  if (!impl_->density || impl_->density->activeVoxelCount() == 0) return m;
  openvdb::CoordBBox bb = impl_->density->evalActiveVoxelBoundingBox();
  auto bdiv = [&](int c) { return int(floorDiv(c, block)); };
  openvdb::Coord b0, b1;
  majorantCellBounds(bb, block, b0, b1);
  m.dims = Eigen::Vector3i(b1.x() - b0.x() + 1, b1.y() - b0.y() + 1, b1.z() - b0.z() + 1);
  m.cellSize = float(block * voxelSize_);
  // Voxel i covers [i - 0.5, i + 0.5) * h, so block b covers [b*block - 0.5, (b+1)*block - 0.5).
  m.origin = Eigen::Vector3f(b0.x() * block - 0.5f, b0.y() * block - 0.5f, b0.z() * block - 0.5f) * float(voxelSize_);
  m.maxDensity.assign(size_t(m.dims.x()) * m.dims.y() * m.dims.z(), 0.f);
  for (auto it = impl_->density->cbeginValueOn(); it; ++it) {
    openvdb::CoordBBox vb;
    it.getBoundingBox(vb);
    for (int z = bdiv(vb.min().z()); z <= bdiv(vb.max().z()); ++z)
      for (int y = bdiv(vb.min().y()); y <= bdiv(vb.max().y()); ++y)
        for (int x = bdiv(vb.min().x()); x <= bdiv(vb.max().x()); ++x) {
          float& cell = m.maxDensity[(size_t(z - b0.z()) * m.dims.y() + (y - b0.y())) * m.dims.x() + (x - b0.x())];
          cell = std::max(cell, *it);
        }
  }
  return m;
}

void FiberVolume::save(const std::filesystem::path& file, const std::map<std::string, std::string>& meta) const {
  if (!impl_->density) throw std::logic_error("FiberVolume::save before finalize");
  // The direction as other tools read it: a Vec3s grid, unpacked for the file.
  openvdb::Vec3SGrid::Ptr orientation = openvdb::Vec3SGrid::create(openvdb::Vec3s(0, 0, 0));
  orientation->setTransform(impl_->orientation->transform().copy());
  orientation->setName("orientation");
  orientation->setVectorType(openvdb::VEC_INVARIANT);
  {
    auto acc = orientation->getAccessor();
    for (auto it = impl_->orientation->cbeginValueOn(); it; ++it) {
      const Eigen::Vector3f e = unpackDirection(*it);
      if (it.isVoxelValue())
        acc.setValue(it.getCoord(), openvdb::Vec3s(e.x(), e.y(), e.z()));
      else
        orientation->fill(it.getBoundingBox(), openvdb::Vec3s(e.x(), e.y(), e.z()), true);
    }
  }
  openvdb::GridPtrVec grids{impl_->density, orientation};
  if (impl_->albedo) grids.push_back(impl_->albedo);
  if (impl_->tensorDiag && impl_->tensorDiag->activeVoxelCount() > 0) {
    grids.push_back(impl_->tensorDiag);
    grids.push_back(impl_->tensorOff);
  }
  openvdb::MetaMap fileMeta;
  for (const auto& [k, v] : meta) fileMeta.insertMeta(k, openvdb::StringMetadata(v));
  fileMeta.insertMeta("voxel_size_mm", openvdb::DoubleMetadata(voxelSize_));
  openvdb::io::File out(file.string());
  out.write(grids, fileMeta);
  out.close();
}

FiberVolume FiberVolume::load(const std::filesystem::path& file) {
  initVdb();
  openvdb::io::File in(file.string());
  in.open();
  auto d = openvdb::gridPtrCast<openvdb::FloatGrid>(in.readGrid("density"));
  auto o = openvdb::gridPtrCast<openvdb::Vec3SGrid>(in.readGrid("orientation"));
  openvdb::Vec3SGrid::Ptr td, to, al;
  if (in.hasGrid("albedo")) al = openvdb::gridPtrCast<openvdb::Vec3SGrid>(in.readGrid("albedo"));
  if (in.hasGrid("direction_tensor_diag") && in.hasGrid("direction_tensor_offdiag")) {
    td = openvdb::gridPtrCast<openvdb::Vec3SGrid>(in.readGrid("direction_tensor_diag"));
    to = openvdb::gridPtrCast<openvdb::Vec3SGrid>(in.readGrid("direction_tensor_offdiag"));
  }
  in.close();
  if (!d || !o) throw std::runtime_error(file.string() + ": expected grids 'density' (float) and 'orientation' (vec3s)");
  FiberVolume v(d->voxelSize()[0], bool(td));
  v.impl_->density = d;
  v.impl_->orientation = openvdb::Int32Grid::create(0);
  v.impl_->orientation->setTransform(o->transform().copy());
  v.impl_->orientation->setName("orientation");
  {
    auto acc = v.impl_->orientation->getAccessor();
    for (auto it = o->cbeginValueOn(); it; ++it) {
      const openvdb::Vec3s& e = *it;
      const Eigen::Vector3f dir(e.x(), e.y(), e.z());
      // A zero or non-finite direction has no octahedral code: the +z axis stands in.
      const int32_t code = dir.allFinite() && dir.squaredNorm() > 0 ? packDirection(dir.normalized()) : packDirection(Eigen::Vector3f::UnitZ());
      if (it.isVoxelValue())
        acc.setValue(it.getCoord(), code);
      else
        v.impl_->orientation->fill(it.getBoundingBox(), code, true);
    }
  }
  v.impl_->tensorDiag = td;
  v.impl_->tensorOff = to;
  v.impl_->albedo = al;
  v.impl_->colored = bool(al);
  return v;
}

struct FiberVolume::Sampler::Impl {
  openvdb::FloatGrid::ConstAccessor density;
  openvdb::Int32Grid::ConstAccessor orientation;
  std::unique_ptr<openvdb::Vec3SGrid::ConstAccessor> tensorDiag, tensorOff, albedo;
  const LeafTable* table;
  float inv;
  Impl(const FiberVolume::Impl& v, double h)
      : density(v.density->getConstAccessor()),
        orientation(v.orientation->getConstAccessor()),
        table(v.leafTable.get()),
        inv(float(1.0 / h)) {
    if (v.albedo) albedo = std::make_unique<openvdb::Vec3SGrid::ConstAccessor>(v.albedo->getConstAccessor());
    if (v.tensorDiag && v.tensorDiag->activeVoxelCount() > 0) {
      tensorDiag = std::make_unique<openvdb::Vec3SGrid::ConstAccessor>(v.tensorDiag->getConstAccessor());
      tensorOff = std::make_unique<openvdb::Vec3SGrid::ConstAccessor>(v.tensorOff->getConstAccessor());
    }
  }
  openvdb::Coord coord(const Eigen::Vector3f& p) const {
    return openvdb::Coord(int(std::floor(p.x() * inv + 0.5f)), int(std::floor(p.y() * inv + 0.5f)), int(std::floor(p.z() * inv + 0.5f)));
  }
};

FiberVolume::Sampler::Sampler(const FiberVolume& v) {
  if (!v.impl_->density) throw std::logic_error("FiberVolume::Sampler before finalize");
  std::call_once(v.impl_->leafTableOnce, [&] { v.impl_->leafTable = buildLeafTable(*v.impl_->density, *v.impl_->orientation); });
  impl_ = std::make_unique<Impl>(*v.impl_, v.voxelSize_);
}
FiberVolume::Sampler::~Sampler() = default;

bool FiberVolume::Sampler::directionTensor(const Eigen::Vector3f& p, Eigen::Matrix3f& T) {
  if (!impl_->tensorDiag) return false;
  const openvdb::Coord ijk = impl_->coord(p);
  openvdb::Vec3s d;
  if (!impl_->tensorDiag->probeValue(ijk, d)) return false;
  const openvdb::Vec3s& o = impl_->tensorOff->getValue(ijk);
  T << d.x(), o.x(), o.y(), o.x(), d.y(), o.z(), o.y(), o.z(), d.z();
  return true;
}

bool FiberVolume::Sampler::albedo(const Eigen::Vector3f& p, Eigen::Vector3f& out) {
  if (!impl_->albedo) return false;
  openvdb::Vec3s a;
  if (!impl_->albedo->probeValue(impl_->coord(p), a)) return false;
  out = Eigen::Vector3f(a.x(), a.y(), a.z());
  return true;
}

// The leaf table's entry for voxel ijk: its density (0 outside the leaves and tiles) and a
// pointer to its orientation value (null where the density is 0 there).
inline float tableDensity(const LeafTable& t, const openvdb::Coord& ijk, const int32_t*& orientation) {
  const unsigned x = unsigned((ijk.x() >> LeafTable::kLog) - t.lo.x()), y = unsigned((ijk.y() >> LeafTable::kLog) - t.lo.y()),
                 z = unsigned((ijk.z() >> LeafTable::kLog) - t.lo.z());
  orientation = nullptr;
  if (x >= unsigned(t.nx) || y >= unsigned(t.ny) || z >= unsigned(t.nz)) return 0.f;
  const LeafTable::Slot& s = t.slots[(size_t(z) * t.ny + y) * t.nx + x];
  if (!s.density) return 0.f;
  const int off = ((ijk.x() & 7) << 6) | ((ijk.y() & 7) << 3) | (ijk.z() & 7);  // LeafNode::coordToOffset
  orientation = s.orientation + off;
  return s.density[off];
}

float FiberVolume::Sampler::lookup(const Eigen::Vector3f& p, Eigen::Vector3f& direction) {
  const openvdb::Coord ijk = impl_->coord(p);
  if (const LeafTable* t = impl_->table) {
    const int32_t* o;
    const float d = tableDensity(*t, ijk, o);
    if (d > 0) direction = unpackDirection(*o);
    return d;
  }
  float d = impl_->density.getValue(ijk);
  if (d > 0) {
    direction = unpackDirection(impl_->orientation.getValue(ijk));
  }
  return d;
}

}  // namespace knit
