// A knit patch as the textured surface of its neural BTF: the far level of detail of a
// garment seen from afar (Rainer et al. 2019, thesis Sec. 2.1; docs/btf-format.md). The
// patch's rectangle on the reference plane z = 0 is covered by the captured tile, repeated as
// the pattern repeats, and shaded by the decoder (src/neural/neural_btf.h) instead of being
// built and tracked as a volume.
//
// Which one a render uses: the scene's knit_patch names the model and a level of detail
// (btf.lod): "volume" or "surface" force one; "auto" draws the surface where a pixel's
// footprint on the patch is at least btf.switch_texels of the BTF's texels (1 by default: the
// BTF is never magnified, since it holds no detail finer than a texel), and the volume where
// the camera comes closer. The footprint is the nearest point of the patch the camera sees.
#pragma once

#include <memory>
#include <string>

#include "render/integrator.h"
#include "scene/scene.h"

namespace knit {

class NeuralBtf;

struct LevelOfDetail {
  bool surface = false;
  bool forced = false;        ///< the scene's btf.lod chose, not the distance
  bool visible = false;       ///< the camera sees some of the patch
  double footprintMm = 0;     ///< a pixel's footprint at the nearest visible point of the patch
  double distanceMm = 0;      ///< that point's distance from the camera
  double texelMm = 0;         ///< the BTF's texel (the larger side)
  double repeatMm = 0;        ///< the tile (the smaller side): the pattern repeat
};

/// The level of detail of the scene's knit patch (which must name a BTF model) for a BTF of
/// the given texel size: its footprint from rays through a grid of the film.
LevelOfDetail chooseLevelOfDetail(const Scene& scene, double texelXMm, double texelYMm);

/// The patch's BTF surface with the model's decoder behind `evaluate` (the model is shared,
/// not copied). Throws knit::InputError naming the scene's btf key where the model's tile is
/// not one repeat of this patch (its size against the repeat's stitches, with the stripes'
/// period), or where the patch has hand-knit irregularity, which a BTF of the regular
/// material does not hold.
BtfSurface btfSurfaceFor(const Scene& scene, std::shared_ptr<const NeuralBtf> model);

/// A btf_surface object's surface: its stitches are the tile's (the tile's size over its
/// stitches), the tiles start at its corner.
BtfSurface btfSurfaceFor(const BtfSurfaceSpec& spec, std::shared_ptr<const NeuralBtf> model);

/// One line for the render's summary: the level chosen and why.
std::string describeLevelOfDetail(const LevelOfDetail& lod);

}  // namespace knit
