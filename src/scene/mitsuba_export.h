// Export of a scene's medium to Mitsuba 3, for side-by-side comparisons (bench/peer_compare.py).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "scene/scene.h"
#include "volume/fiber_volume.h"

namespace knit {

/// Writes DIR/sigma_t.vol (extinction per mm per unit projected area: k rho / pi for the SGGX
/// phase function, whose projected area Mitsuba multiplies in itself, so that both renderers
/// model the same direction-dependent extinction; k rho / 4 for isotropic scattering),
/// DIR/S.vol (the SGGX matrix of every voxel,
/// six channels xx, yy, zz, xy, xz, yz: fiber-like from its direction, or from its direction
/// tensor where kept) as dense Mitsuba "VOL" version 3 float32 grids over the active
/// voxels' bounding box, and DIR/scene.json with what a Mitsuba scene needs: camera, lights,
/// ground, the grids' bounding box, albedo and integrator settings.
void exportMitsuba(const Scene& scene, const FiberVolume& volume, const std::filesystem::path& dir);

/// Why exportMitsuba would refuse this scene (an albedo grid from stripes, or a phase function
/// Mitsuba 3 does not have), or "" when it can be exported: checked before any work.
std::string mitsubaExportRefusal(const Scene& scene);

/// The files exportMitsuba writes into `dir`.
std::vector<std::filesystem::path> mitsubaExportFiles(const std::filesystem::path& dir);

}  // namespace knit
