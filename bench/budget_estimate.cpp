// The memory estimate of a scene's build (scene/fiber_object.h estimateBuild) beside what the
// build then used: touched blocks against the medium's leaf nodes, estimated peak against the
// process's peak resident memory. One configuration per process, so the peak is its own:
//   budget_estimate SCENE.json [VOXEL_MM|curves]   (bench/budget-estimate.sh runs a table)
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "scene/fiber_object.h"
#include "scene/scene.h"

using namespace knit;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: budget_estimate SCENE.json [VOXEL_MM|curves]\n");
    return 2;
  }
  Scene sc = loadScene(argv[1]);
  const bool curves = argc > 2 && std::string(argv[2]) == "curves";
  if (argc > 2 && !curves) sc.object.voxelSizeMm = std::atof(argv[2]);
  const double v = curves ? 0 : objectVoxelSize(sc);
  const BuildEstimate e = estimateBuild(sc, v);
  rusage before{};
  getrusage(RUSAGE_SELF, &before);
  BuildStats st;
  double actualBlocks = 0, actualBytes = 0;
  if (curves) {
    const FiberCurves c = buildFiberCurves(sc, {}, &st);
    actualBytes = double(c.memoryBytes());
  } else {
    const FiberVolume vol = buildFiberVolume(sc, {}, &st);
    actualBlocks = double(vol.leafCount());
    actualBytes = double(vol.memoryBytes());
  }
  rusage after{};
  getrusage(RUSAGE_SELF, &after);
  // scene, voxel, yarn mm (estimate, built), fiber vertices (estimate, built), blocks
  // (estimate, built), bytes (estimated peak, peak RSS growth, peak RSS), final structure bytes
  std::printf("%s,%s,%.1f,%.1f,%.0f,%zu,%.0f,%.0f,%.0f,%.0f,%.0f,%.0f\n", argv[1], curves ? "curves" : std::to_string(v).c_str(),
              e.yarnLengthMm, st.yarnLengthMm, e.fiberVertices, st.fiberVertices, e.blocks, actualBlocks,
              (curves ? e.curvesBytes : e.mediumBytes) + e.batchBytes, double(after.ru_maxrss - before.ru_maxrss) * 1024.0,
              double(after.ru_maxrss) * 1024.0, actualBytes);
  return 0;
}
