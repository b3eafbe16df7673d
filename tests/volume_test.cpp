// Voxelization: conservation of fiber volume, orientation, and .vdb round trips.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <filesystem>

#include <openvdb/openvdb.h>

#include "volume/fiber_volume.h"
#include "yarn/generator.h"

using namespace knit;

namespace {
FiberSet bentYarn() {
  YarnParams y;
  y.fibersPerPly = 24;
  FiberSet f = generateYarn(y, 12.0, 4);
  // Bend it into an arc so fibers cross voxels at all angles.
  for (auto& fib : f)
    for (auto& p : fib.points) {
      double a = p.z() / 10.0, r = 10.0 + p.x();
      p = Eigen::Vector3f(float(r * std::cos(a)), p.y(), float(r * std::sin(a)));
    }
  return f;
}
}  // namespace

TEST(Volume, TotalDensityEqualsFiberVolume) {
  FiberSet f = bentYarn();
  for (double h : {0.05, 0.1, 0.3}) {
    FiberVolume v(h);
    v.addFibers(f);
    v.finalize();
    EXPECT_NEAR(v.totalVolume(), totalVolume(f), 0.02 * totalVolume(f)) << "voxel " << h;
    EXPECT_GT(v.activeVoxelCount(), 0u);
  }
}

TEST(Volume, OrientationFollowsTheFibers) {
  // Parallel straight fibers along x: every voxel's dominant direction is +-x.
  FiberSet f(10);
  for (int i = 0; i < 10; ++i) {
    f[i].radiusX = f[i].radiusY = 0.01f;
    for (int k = 0; k <= 40; ++k) f[i].points.emplace_back(0.1f * k, 0.03f * i, 0.f);
  }
  FiberVolume v(0.1);
  v.addFibers(f);
  v.finalize();
  FiberVolume::Sampler s(v);
  Eigen::Vector3f dir;
  for (float x = 0.5f; x < 3.5f; x += 0.3f) {
    ASSERT_GT(s.lookup(Eigen::Vector3f(x, 0.1f, 0.f), dir), 0.f);
    EXPECT_NEAR(std::abs(dir.x()), 1.0f, 1e-4f);
  }
}

TEST(Volume, VdbRoundTripKeepsGridsAndMetadata) {
  FiberSet f = bentYarn();
  FiberVolume v(0.1);
  v.addFibers(f);
  v.finalize();
  auto path = std::filesystem::temp_directory_path() / "knit_volume_test.vdb";
  v.save(path, {{"scene", "test"}});
  FiberVolume w = FiberVolume::load(path);
  EXPECT_EQ(w.activeVoxelCount(), v.activeVoxelCount());
  EXPECT_DOUBLE_EQ(w.voxelSize(), 0.1);
  EXPECT_NEAR(w.totalVolume(), v.totalVolume(), 1e-9 * v.totalVolume());
  std::filesystem::remove(path);
}

TEST(Volume, MajorantsBoundEveryVoxel) {
  FiberSet f = bentYarn();
  FiberVolume v(0.1);
  v.addFibers(f);
  v.finalize();
  MajorantGrid m = v.majorants(8);
  FiberVolume::Sampler s(v);
  Eigen::Vector3f dir, lo, hi;
  v.worldBounds(lo, hi);
  int checked = 0;
  for (float x = lo.x(); x < hi.x(); x += 0.137f)
    for (float y = lo.y(); y < hi.y(); y += 0.111f)
      for (float z = lo.z(); z < hi.z(); z += 0.173f) {
        float d = s.lookup(Eigen::Vector3f(x, y, z), dir);
        if (d <= 0) continue;
        Eigen::Vector3i c = ((Eigen::Vector3f(x, y, z) - m.origin) / m.cellSize).array().floor().cast<int>();
        ASSERT_TRUE((c.array() >= 0).all() && (c.array() < m.dims.array()).all());
        EXPECT_GE(m.at(c.x(), c.y(), c.z()), d);
        ++checked;
      }
  EXPECT_GT(checked, 100);
}

TEST(Volume, DirectionTensorWhereFibersOfTwoDirectionsMeet) {
  // Two perpendicular layers of straight fibers (along x and along y) overlap at the origin:
  // voxels there hold T = (x x^T + y y^T) / 2 (eigenvalues 1/2, 1/2, 0); voxels with one
  // direction hold none; without keepTensors nothing is stored.
  FiberSet f;
  for (int i = -5; i <= 5; ++i)
    for (int axis = 0; axis < 2; ++axis) {
      Fiber fib;
      fib.radiusX = fib.radiusY = 0.01f;
      for (int k = -40; k <= 40; ++k) {
        float a = 0.05f * k, b = 0.02f * i;
        fib.points.emplace_back(axis == 0 ? a : b, axis == 0 ? b : a, 0.f);
      }
      f.push_back(fib);
    }
  FiberVolume v(0.1, true);
  v.addFibers(f);
  v.finalize();
  FiberVolume::Sampler s(v);
  Eigen::Matrix3f T;
  ASSERT_TRUE(s.directionTensor(Eigen::Vector3f(0, 0, 0), T));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es(T);
  EXPECT_NEAR(es.eigenvalues()(2), 0.5f, 0.05f);
  EXPECT_NEAR(es.eigenvalues()(1), 0.5f, 0.05f);
  EXPECT_NEAR(es.eigenvalues()(0), 0.0f, 1e-4f);
  EXPECT_NEAR(T(2, 2), 0.f, 1e-5f);
  EXPECT_FALSE(s.directionTensor(Eigen::Vector3f(1.5f, 0, 0), T));  // only x fibers there
  EXPECT_GT(v.mixedVoxelCount(), 0u);
  FiberVolume w(0.1);
  w.addFibers(f);
  w.finalize();
  EXPECT_EQ(w.mixedVoxelCount(), 0u);
}

TEST(Volume, AlbedoGridIsTheVolumeWeightedMeanOfItsFibers) {
  // Two bundles along x: red at y = 0, blue at y = 2 (apart), and where a thick red fiber and a
  // thin blue one share voxels at y = 4 the voxel's albedo is their volume-weighted mean.
  auto line = [](float y, float radius) {
    Fiber f;
    f.radiusX = f.radiusY = radius;
    for (int k = 0; k <= 40; ++k) f.points.emplace_back(0.1f * k, y, 0.f);
    return f;
  };
  const Eigen::Vector3f red(0.9f, 0.1f, 0.1f), blue(0.1f, 0.2f, 0.9f);
  const Eigen::Vector3f lo = Eigen::Vector3f::Constant(-1e9f), hi = Eigen::Vector3f::Constant(1e9f);
  FiberVolume v(0.1);
  v.addFibers({line(0, 0.02f), line(4, 0.02f)}, lo, hi, red);
  v.addFibers({line(2, 0.02f), line(4, 0.01f)}, lo, hi, blue);
  v.finalize();
  ASSERT_TRUE(v.hasAlbedo());
  FiberVolume::Sampler s(v);
  Eigen::Vector3f a;
  ASSERT_TRUE(s.albedo(Eigen::Vector3f(2.05f, 0, 0), a));
  EXPECT_LT((a - red).norm(), 1e-5f);
  ASSERT_TRUE(s.albedo(Eigen::Vector3f(2.05f, 2, 0), a));
  EXPECT_LT((a - blue).norm(), 1e-5f);
  ASSERT_TRUE(s.albedo(Eigen::Vector3f(2.05f, 4, 0), a));
  const Eigen::Vector3f mixed = (4 * red + 1 * blue) / 5;  // cross-sections 4:1
  EXPECT_LT((a - mixed).norm(), 1e-4f);
  EXPECT_FALSE(s.albedo(Eigen::Vector3f(2.05f, 1, 0), a));  // no fiber there
  // Saved and read back, the grid is there under its name.
  const auto file = std::filesystem::temp_directory_path() / "knit_albedo_test.vdb";
  v.save(file, {});
  FiberVolume w = FiberVolume::load(file);
  std::filesystem::remove(file);
  ASSERT_TRUE(w.hasAlbedo());
  FiberVolume::Sampler sw(w);
  ASSERT_TRUE(sw.albedo(Eigen::Vector3f(2.05f, 4, 0), a));
  EXPECT_LT((a - mixed).norm(), 1e-4f);
  // A volume without albedos has no grid, and the two kinds of call do not mix.
  FiberVolume plain(0.1);
  plain.addFibers({line(0, 0.02f)});
  EXPECT_THROW(plain.addFibers({line(1, 0.02f)}, lo, hi, red), std::logic_error);
  plain.finalize();
  EXPECT_FALSE(plain.hasAlbedo());
}

TEST(Volume, BlocksFinalizedOnceUnreachedGiveTheSameGrids) {
  // Eight copies of the bent yarn stacked 1 mm apart in y, each reaching into its neighbours'
  // voxel blocks (the yarn is 1.4 mm across), with an albedo each and direction tensors: the
  // rows of a patch. Built with the blocks that no later copy reaches finalized after every
  // copy (reach: the later copies' bounding boxes), the grids are bit for bit those of one
  // finalize at the end, while the accumulators open at once are those of a few copies.
  const FiberSet base = bentYarn();
  const int copies = 8;
  std::vector<FiberSet> rows(copies, base);
  std::vector<Eigen::AlignedBox3f> boxes(copies);
  for (int r = 0; r < copies; ++r)
    for (auto& f : rows[r])
      for (auto& p : f.points) {
        p.y() += float(r);
        boxes[r].extend(p);
      }
  auto albedo = [](int r) { return Eigen::Vector3f(0.1f + 0.1f * r, 0.5f, 0.9f - 0.1f * r); };
  const Eigen::Vector3f lo = Eigen::Vector3f::Constant(-1e9f), hi = Eigen::Vector3f::Constant(1e9f);
  const double h = 0.1;
  FiberVolume once(h, true), streamed(h, true);
  size_t peakAfterFlush = 0;
  for (int r = 0; r < copies; ++r) {
    once.addFibers(rows[r], lo, hi, albedo(r));
    streamed.addFibers(rows[r], lo, hi, albedo(r));
    streamed.finalizeUnreached(std::vector<Eigen::AlignedBox3f>(boxes.begin() + r + 1, boxes.end()));
    peakAfterFlush = std::max(peakAfterFlush, streamed.openBlocks());
  }
  once.finalize();
  streamed.finalize();
  EXPECT_EQ(streamed.openBlocks(), 0u);
  ASSERT_EQ(streamed.activeVoxelCount(), once.activeVoxelCount());
  ASSERT_EQ(streamed.mixedVoxelCount(), once.mixedVoxelCount());
  ASSERT_GT(once.mixedVoxelCount(), 0u);
  EXPECT_EQ(streamed.totalVolume(), once.totalVolume());
  // Every voxel of the bounds: density, direction, tensor and albedo identical.
  Eigen::Vector3f wlo, whi;
  once.worldBounds(wlo, whi);
  FiberVolume::Sampler a(once), b(streamed);
  size_t compared = 0;
  for (float z = wlo.z() + 0.05f; z < whi.z(); z += 0.1f)
    for (float y = wlo.y() + 0.05f; y < whi.y(); y += 0.1f)
      for (float x = wlo.x() + 0.05f; x < whi.x(); x += 0.1f) {
        const Eigen::Vector3f p(x, y, z);
        Eigen::Vector3f da, db, ca, cb;
        const float va = a.lookup(p, da), vb = b.lookup(p, db);
        ASSERT_EQ(va, vb) << x << " " << y << " " << z;
        if (va <= 0) continue;
        ++compared;
        ASSERT_EQ(da, db);
        Eigen::Matrix3f ta, tb;
        const bool ha = a.directionTensor(p, ta), hb = b.directionTensor(p, tb);
        ASSERT_EQ(ha, hb);
        if (ha) {
          ASSERT_EQ(ta, tb);
        }
        ASSERT_TRUE(a.albedo(p, ca) && b.albedo(p, cb));
        ASSERT_EQ(ca, cb);
      }
  EXPECT_EQ(compared, once.activeVoxelCount());
  // Each copy meets only its neighbours: at most three copies' blocks are open at once.
  EXPECT_GT(streamed.peakOpenBlocks(), 0u);
  EXPECT_LT(double(streamed.peakOpenBlocks()), 3.5 / copies * double(once.leafCount()));
  EXPECT_LT(peakAfterFlush, streamed.peakOpenBlocks());
  // A box that was too small is an error, not a silently wrong voxel.
  FiberVolume wrong(h);
  wrong.addFibers(rows[0]);
  wrong.finalizeUnreached({});
  EXPECT_EQ(wrong.openBlocks(), 0u);
  EXPECT_THROW(wrong.addFibers(rows[0]), std::logic_error);
  wrong.finalize();
  EXPECT_THROW(wrong.addFibers(rows[7]), std::logic_error);
}

TEST(Volume, DirectionsKeepTheirAngleInMemoryAndInVdbFiles) {
  // Straight fibers along directions all over the sphere (both signs of z, the axes, the
  // octahedron's edges): the stored direction (a 32-bit octahedral code in memory, Vec3s in
  // the file) is the fibers' own within 1e-4 rad, before and after a .vdb round trip.
  std::vector<Eigen::Vector3f> dirs = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, -1}, {1, 1, 0}, {1, -1, 0}, {0.3f, -0.2f, -0.93f},
                                       {-0.5f, 0.5f, 0.7f}, {-0.7f, -0.1f, -0.7f}, {0.2f, 0.9f, -0.4f}, {-1, 1, -1}, {0.05f, 0.01f, -1}};
  const auto path = std::filesystem::temp_directory_path() / "knit_direction_test.vdb";
  for (Eigen::Vector3f t : dirs) {
    t.normalize();
    FiberSet f(1);
    f[0].radiusX = f[0].radiusY = 0.01f;
    for (int k = -20; k <= 20; ++k) f[0].points.push_back(0.1f * k * t);
    FiberVolume v(0.1);
    v.addFibers(f);
    v.finalize();
    v.save(path, {});
    FiberVolume w = FiberVolume::load(path);
    for (const FiberVolume* vol : {&v, &w}) {
      FiberVolume::Sampler s(*vol);
      Eigen::Vector3f d;
      ASSERT_GT(s.lookup(Eigen::Vector3f::Zero(), d), 0.f);
      EXPECT_NEAR(d.norm(), 1.f, 1e-5f);
      EXPECT_LT(d.cross(t).norm(), 1e-4f) << t.transpose() << " got " << d.transpose();  // the sine of the angle
    }
  }
  std::filesystem::remove(path);
}

// The renderer's lookups (a table of the grids' leaves) read exactly what OpenVDB's accessors
// read, in a file holding what a voxelizer never writes: tiles of both grids at two levels,
// a leaf inside an orientation tile, negative coordinates, and a far-away leaf that makes the
// leaves' bounding box too sparse for the table (the accessors then serve the lookups).
TEST(Volume, LookupsReadWhatOpenVdbReads) {
  for (bool sparse : {false, true}) {
    openvdb::initialize();
    auto density = openvdb::FloatGrid::create(0.f);
    auto orientation = openvdb::Vec3SGrid::create(openvdb::Vec3s(0, 0, 0));
    const auto xform = openvdb::math::Transform::createLinearTransform(0.1);
    density->setTransform(xform);
    orientation->setTransform(xform->copy());
    density->setName("density");
    orientation->setName("orientation");
    auto& dt = density->tree();
    auto& ot = orientation->tree();
    dt.addTile(1, openvdb::Coord(-16, 0, 8), 0.25f, true);      // one leaf's region (8^3)
    dt.addTile(2, openvdb::Coord(128, 0, 0), 0.5f, true);       // an internal node's (128^3)
    ot.addTile(2, openvdb::Coord(128, 0, 0), openvdb::Vec3s(0, 0, 1), true);
    ot.addTile(1, openvdb::Coord(-16, 0, 8), openvdb::Vec3s(1, 0, 0), true);
    for (int i = -20; i < 140; i += 3)  // leaves, some inside the tiles' regions
      for (int j = -5; j < 12; j += 2) {
        dt.setValue(openvdb::Coord(i, j, 2), 0.01f * float((i + 40) % 37));
        ot.setValue(openvdb::Coord(i, j, 2), openvdb::Vec3s(0.6f, -0.8f, 0.f));
      }
    if (sparse) dt.setValue(openvdb::Coord(20000, -9000, 7000), 0.3f);
    const auto path = std::filesystem::temp_directory_path() / "knit_volume_lookup_test.vdb";
    openvdb::io::File(path.string()).write({density, orientation});
    FiberVolume v = FiberVolume::load(path);
    std::filesystem::remove(path);
    FiberVolume::Sampler s(v);
    const auto dAcc = density->getConstAccessor();
    const auto oAcc = orientation->getConstAccessor();
    size_t nonzero = 0;
    for (int i = -40; i < 300; ++i)
      for (int j = -10; j < 20; ++j)
        for (int k = -4; k < 20; k += 3) {
          const openvdb::Coord ijk(i, j, k);
          Eigen::Vector3f dir(9, 9, 9);
          const float d = s.lookup(Eigen::Vector3f(0.1f * float(i), 0.1f * float(j), 0.1f * float(k)), dir);
          ASSERT_EQ(d, dAcc.getValue(ijk)) << ijk << (sparse ? " (sparse)" : "");
          if (d > 0) {
            ++nonzero;
            const openvdb::Vec3s o = oAcc.getValue(ijk);
            const Eigen::Vector3f e = o.lengthSqr() > 0 ? Eigen::Vector3f(o.x(), o.y(), o.z()).normalized() : Eigen::Vector3f::UnitZ();
            ASSERT_GT(dir.dot(e), 0.9999f) << ijk;
          }
        }
    EXPECT_GT(nonzero, 10000u);
  }
}
