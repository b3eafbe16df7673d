// Voxelized fibers: sparse OpenVDB grids of fiber volume fraction ("density") and dominant
// fiber direction ("orientation", held in memory as a 32-bit octahedral code and written to
// files as Vec3s). OpenVDB stays inside this module's .cpp files.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "yarn/fiber.h"

namespace knit {

/// Coarse grid of maximum density per block of voxels, walked by the renderer's 3D DDA so
/// that empty space costs nothing.
struct MajorantGrid {
  Eigen::Vector3f origin;   ///< world position of the grid's minimum corner (mm)
  float cellSize = 1;       ///< world size of one block (mm)
  Eigen::Vector3i dims{0, 0, 0};
  std::vector<float> maxDensity;  ///< x fastest

  float at(int x, int y, int z) const { return maxDensity[(size_t(z) * dims.y() + y) * dims.x() + x]; }
};

/// A voxelized fiber medium. Voxel (i, j, k) is the cube of side voxelSize centered at
/// world position (i, j, k) * voxelSize (OpenVDB's cell-centered index space).
class FiberVolume {
 public:
  /// `keepTensors`: also store the direction tensor where fibers of several directions meet
  /// (what the SGGX phase function uses; it costs about as much memory as the other grids).
  explicit FiberVolume(double voxelSizeMm, bool keepTensors = false);
  ~FiberVolume();
  FiberVolume(FiberVolume&&) noexcept;
  FiberVolume& operator=(FiberVolume&&) noexcept;

  /// Accumulates fibers: each segment is cut into steps of at most one voxel and its volume
  /// (length times pi t_x t_y) is splatted trilinearly onto the 8 nearest voxels, so the
  /// grid's total volume equals the fibers' volume; the fiber direction is accumulated as a
  /// structure tensor sum(w t t^T). Deterministic for a given order of calls.
  void addFibers(const FiberSet& fibers);
  /// As addFibers, keeping only the fiber steps whose midpoint lies in the box [lo, hi] (mm):
  /// what lies outside the view is not voxelized.
  void addFibers(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi);
  /// As above, for fibers of the given single-scattering albedo: the volume then also gets an
  /// "albedo" grid, each voxel the volume-weighted mean albedo of its fibers. All fibers of a
  /// volume come with an albedo or none does.
  void addFibers(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f& albedo);
  /// Whether the volume has an albedo grid.
  bool hasAlbedo() const;

  /// Builds the OpenVDB grids: density = accumulated volume / voxel volume; orientation =
  /// the principal eigenvector of the voxel's direction tensor T = sum(w t t^T) / sum(w);
  /// and, if kept, where fibers of several directions meet (second eigenvalue above a tenth of
  /// the first), T itself in "direction_tensor_diag" (xx, yy, zz) and "direction_tensor_offdiag"
  /// (xy, xz, yz), from which the SGGX phase function builds S = I - (1 - g^2) T.
  void finalize();
  /// Finalizes now the accumulation blocks that no fiber still to be added can reach, given
  /// boxes (mm) that together bound the points of every such fiber: their voxels get their
  /// final values (the same as finalize would give them) and their accumulators are freed.
  /// A build that adds its fibers in order, as a patch adds its rows, so holds the
  /// accumulators of the rows it is among instead of the whole object's. Fibers added into
  /// a block finalized this way throw std::logic_error; finalize() does the rest.
  void finalizeUnreached(const std::vector<Eigen::AlignedBox3f>& reach);
  /// Accumulation blocks alive now (added to and not yet finalized), and the most at once.
  size_t openBlocks() const;
  size_t peakOpenBlocks() const;

  double voxelSize() const { return voxelSize_; }
  size_t activeVoxelCount() const;
  /// Voxels where fibers of several directions meet (those with a direction tensor).
  size_t mixedVoxelCount() const;
  size_t memoryBytes() const;
  /// Leaf nodes (8^3 voxels, aligned as the accumulation blocks) of the density grid.
  size_t leafCount() const;
  /// Sum over voxels of density times voxel volume (mm^3).
  double totalVolume() const;
  /// World bounds of the active voxels (mm), empty (min > max) if none.
  void worldBounds(Eigen::Vector3f& lo, Eigen::Vector3f& hi) const;
  /// Maximum of density over blocks of `block` voxels.
  MajorantGrid majorants(int block) const;
  /// The number of cells majorants(block) holds (dense over the active voxels' bounding box).
  size_t majorantCellCount(int block) const;

  /// A box of constant density and fiber direction over the voxels whose centres lie in
  /// [lo, hi] (mm): the homogeneous medium of validation scenes (Beer-Lambert, furnace).
  static FiberVolume uniformBox(double voxelSizeMm, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float density,
                                const Eigen::Vector3f& direction);

  /// The accumulation blocks (of blockSide()^3 voxels) that addFibers would touch with these
  /// fibers at this voxel size, counted without allocating them: what the medium's memory
  /// grows with (core/budget.h estimates from it before building).
  static size_t touchedBlocks(const FiberSet& fibers, double voxelSizeMm);
  static int blockSide();
  /// Bytes of an open accumulation block: its accumulator, albedo sums where kept, and their
  /// hash-map nodes and insertion-order entry.
  static double accumulatorBytesPerBlock(bool albedo);
  /// Bytes of a finalized block: the OpenVDB leaves of every grid built for it, each with its
  /// value mask and node overhead, and its key in the set of finalized blocks.
  static double gridBytesPerBlock(bool albedo, bool tensors);

  /// Writes grids "density" (fog volume), "orientation" (Vec3s, unpacked for the file: for the
  /// time of the write a Vec3s grid beside the packed one) and, if any, "albedo" and the
  /// direction tensors, with the given metadata.
  void save(const std::filesystem::path& file, const std::map<std::string, std::string>& meta) const;
  /// Reads a file written by save().
  static FiberVolume load(const std::filesystem::path& file);

  /// Per-thread point lookups (nearest voxel) with cached OpenVDB accessors.
  class Sampler {
   public:
    explicit Sampler(const FiberVolume& v);
    ~Sampler();
    /// Density (volume fraction) at world position p (mm); direction set when density > 0.
    float lookup(const Eigen::Vector3f& p, Eigen::Vector3f& direction);
    /// The direction tensor at p, if the voxel holds fibers of several directions.
    bool directionTensor(const Eigen::Vector3f& p, Eigen::Matrix3f& T);
    /// The voxel's albedo at p, if the volume has an albedo grid and the voxel a value.
    bool albedo(const Eigen::Vector3f& p, Eigen::Vector3f& out);

   private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
  };

  struct Impl;

 private:
  void addFibersImpl(const FiberSet& fibers, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f* albedo);
  double voxelSize_;
  bool keepTensors_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace knit
