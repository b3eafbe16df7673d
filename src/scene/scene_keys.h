// The key tables of a scene file (core/param_table.h), one per object type: what scene.cpp
// reads and range-checks, and what docs/scene-format.md shows (`knitdocs` writes its tables
// from these). Keys whose form no table type has (a pattern, a yarn, a resolution) are custom
// rows, read by scene.cpp's own code. Included by scene.cpp only.
#pragma once

#include "core/param_table.h"
#include "scene/scene.h"

namespace knit::scene_keys {

// The largest length (mm: a kilometre) and radiance a scene may give, so that the camera's,
// the lights' and the ground's arithmetic stays finite (1e300 was accepted, and overflowed).
constexpr double kLarge = 1e6;

const ParamTable<CameraSpec>& camera();
const ParamTable<FilmSpec>& film();
const ParamTable<IntegratorSpec>& integrator();
const ParamTable<LightSpec>& sun();
const ParamTable<LightSpec>& environment();
const ParamTable<LightSpec>& sphere();
const ParamTable<GroundSpec>& ground();
/// knit_patch's own keys, straight_yarn's own, and those both have.
const ParamTable<FiberObject>& knitPatch();
const ParamTable<FiberObject>& straightYarn();
const ParamTable<FiberObject>& fiberCommon();
const ParamTable<Irregularity>& irregularity();
const ParamTable<FiberObject>& relax();
const ParamTable<FiberObject::Stripe>& stripe();
const ParamTable<FiberObject::BtfLod>& btfLod();
const ParamTable<BtfSurfaceSpec>& btfSurface();

}  // namespace knit::scene_keys
