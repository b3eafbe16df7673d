#include "scene/scene_keys.h"

namespace knit {

namespace {

template <class S>
Param<S> custom(std::string key, std::string type, std::string byDefault) {
  return Param<S>{std::move(key), ParamCustom{std::move(type), std::move(byDefault)}};
}

}  // namespace

// Each function builds its table once (static local), so parsing a scene costs no allocation
// beyond the first.
namespace scene_keys {

const ParamTable<CameraSpec>& camera() {
  using C = CameraSpec;
  static const ParamTable<C> t = {
      Param<C>{"position", &C::position}.in(-kLarge, kLarge).inUnit("mm").means("eye position"),
      Param<C>{"target", &C::target}.in(-kLarge, kLarge).inUnit("mm").means("point looked at (must differ from `position`)"),
      Param<C>{"up", &C::up}.in(-kLarge, kLarge).means("up direction (not parallel to the view direction)"),
      Param<C>{"fov_deg", &C::fovDeg}.in(0, 180, true, true).inUnit("degrees").means("vertical field of view"),
      custom<C>("resolution", "[width, height] integers in [1, 16384]", "[512, 512]").inUnit("pixels").means("image size"),
  };
  return t;
}

const ParamTable<FilmSpec>& film() {
  using F = FilmSpec;
  static const ParamTable<F> t = {
      Param<F>{"exposure_ev", &F::exposureEv}.in(-20, 20).inUnit("stops").means(
          "exposure of the tone-mapped PNG (the EXR stays linear)"),
  };
  return t;
}

const ParamTable<IntegratorSpec>& integrator() {
  using I = IntegratorSpec;
  static const ParamTable<I> t = {
      Param<I>{"spp", &I::spp}.in(1, 1 << 20).means("samples per pixel (`--spp` overrides)"),
      Param<I>{"max_depth", &I::maxDepth}.in(1, 100000).means("scattering events per path"),
      Param<I>{"rr_depth", &I::rrDepth}.in(0, 100000).means("Russian roulette starts after this many events"),
      Param<I>{"seed", &I::seed}.means("random seed (`--seed` overrides)"),
  };
  return t;
}

const ParamTable<LightSpec>& sun() {
  using L = LightSpec;
  static const ParamTable<L> t = {
      Param<L>{"direction", &L::direction}.in(-kLarge, kLarge).means("toward the sun, not zero; normalized on read"),
      Param<L>{"irradiance", &L::color}.in(0, kLarge).means("irradiance on a plane facing the sun"),
  };
  return t;
}

const ParamTable<LightSpec>& environment() {
  using L = LightSpec;
  static const ParamTable<L> t = {
      Param<L>{"radiance", &L::color}.in(0, kLarge).means("radiance seen by every ray that leaves the scene"),
  };
  return t;
}

const ParamTable<LightSpec>& sphere() {
  using L = LightSpec;
  static const ParamTable<L> t = {
      Param<L>{"position", &L::position}.in(-kLarge, kLarge).inUnit("mm").means("centre"),
      Param<L>{"radius_mm", &L::radius}.in(0, kLarge, true).inUnit("mm").means("radius"),
      Param<L>{"radiance", &L::color}.in(0, kLarge).means("radiance leaving its surface"),
  };
  return t;
}

const ParamTable<GroundSpec>& ground() {
  using G = GroundSpec;
  static const ParamTable<G> t = {
      Param<G>{"height_mm", &G::heightMm}.in(-kLarge, kLarge).inUnit("mm").means(
          "the plane z = height, below the patch's wrong side"),
      Param<G>{"albedo", &G::albedo}.in(0, 1).means("Lambertian albedo"),
  };
  return t;
}

const ParamTable<FiberObject>& knitPatch() {
  using P = FiberObject;
  static const ParamTable<P> t = {
      custom<P>("pattern", "string or array", "`\"stockinette\"`")
          .means("a name (`stockinette`, `reverse_stockinette`, `garter`, `rib1x1`, `rib2x2`, `seed`, `moss`, `basketweave`, "
                 "`checkerboard`, `diamond`), a chart as an array of rows of `K`/`P` **bottom row first**, or a path to a "
                 "pattern file (relative to the scene file)"),
      custom<P>("stitches", "[columns, rows] integers in [1, 400]", "[12, 12]")
          .inUnit("stitches")
          .means("patch size; the pattern's repeat is tiled from the bottom left"),
      Param<P>{"stitch_width_mm", &P::stitchWidthMm}.in(0, 100, true).inUnit("mm").means("wale spacing"),
      Param<P>{"stitch_height_mm", &P::stitchHeightMm}.in(0, 100, true).inUnit("mm").means("course (row) spacing"),
      custom<P>("irregularity", "object (below)", "none")
          .means("hand-knit unevenness: one smooth displacement of the whole patch (bicubic Catmull-Rom), so loops stay "
                 "pulled through each other"),
      custom<P>("relax", "boolean or object (below)", "false")
          .means("relax yarn contacts before the fibers are laid (stitch/relax.h): the rows that are built, and one more "
                 "on each side, are moved until no two non-adjacent pieces of yarn are closer than 1.95 radii at contacts "
                 "(0.13 s for the default 12x12 stockinette patch). That radius is the yarn's, or less where the stitch is "
                 "narrower than 8 yarn radii or lower than 4.5 (the yarn is squashed there). The build's report line gives "
                 "the closest yarn before and after, the change of yarn length and the radius at contacts when it is "
                 "squashed"),
      custom<P>("stripes", "array of stripe objects (below)", "none")
          .means("colour stripes, from the bottom row up and repeated: each stripe's rows get its albedo, which the medium "
                 "keeps in an `albedo` grid (the volume-weighted mean of the fibers in each voxel, saved with `--save-vdb`) "
                 "and the curve reference on each fiber; without it every row has `albedo`. `--export-mitsuba` refuses a "
                 "striped scene (it writes one albedo). Example: scenes/stripes.json, rendered in docs/images/stripes.png"),
      custom<P>("btf", "object (below)", "none")
          .means("the material's neural BTF as the patch's far level of detail (scene/btf_surface.h)"),
  };
  return t;
}

const ParamTable<FiberObject>& straightYarn() {
  using P = FiberObject;
  static const ParamTable<P> t = {
      Param<P>{"length_mm", &P::lengthMm}.in(0, 10000, true).inUnit("mm").means("yarn length, laid along x and centred on the origin"),
  };
  return t;
}

const ParamTable<FiberObject>& fiberCommon() {
  using P = FiberObject;
  static const ParamTable<P> t = {
      custom<P>("yarn", "object or string", "docs/yarn-format.md's").means("the yarn model's parameters, or a yarn file"),
      Param<P>{"albedo", &P::albedo}.in(0, 1).means("single-scattering albedo of the fibers"),
      Param<P>{"roughness", &P::roughness}.in(0.02, 1).means(
          "width of the fiber flakes' lobe: the standard deviation of Jakob et al. 2010's Gaussian, or SGGX's g"),
      Param<P>{"phase_function", choiceOf<P, PhaseKind>(&P::phaseFunction, {{"fiber_microflake", PhaseKind::FiberMicroflake},
                                                                             {"sggx", PhaseKind::Sggx},
                                                                             {"sggx_diffuse", PhaseKind::SggxDiffuse},
                                                                             {"isotropic", PhaseKind::Isotropic}})}
          .means("the specular fiber microflake of Jakob et al. 2010, or the specular SGGX of Heitz et al. 2015: "
                 "S = g² f fᵀ + I − f fᵀ for a voxel of one fiber direction f, and S = I − (1 − g²) T from the voxel's "
                 "direction tensor T where fibers of several directions meet (kept only for this phase function); "
                 "projected area divided by π to match; `sggx_diffuse`, the same SGGX with diffuse flakes (Heitz et al. "
                 "2015, Eq. 17: each visible flake reflects with a cosine lobe); or isotropic scattering with the "
                 "projected area of a sphere, 1/4 (for validation and comparisons)"),
      Param<P>{"extinction", choiceOf<P, bool>(&P::isotropicExtinction, {{"fiber", false}, {"isotropic", true}})}.means(
          "`fiber`: σ_t(ω) = k ρ σ(ω), direction-dependent as the microflake model has it; `isotropic`: k ρ times σ "
          "averaged over all directions, as media without microflake extinction model it"),
      custom<P>("voxel_size_mm", "`\"auto\"` or number in [0.005, 10]", "`\"auto\"`")
          .inUnit("mm")
          .means("voxel size; `auto` uses the camera's pixel footprint at the object's centre (one voxel per pixel), "
                 "clamped to [0.005, 1] mm, and coarsened (with a warning) where the medium would pass the memory budget "
                 "(`--max-memory`, `KNIT_MAX_MEMORY`, 16 GiB by default); a number whose medium would pass it is refused "
                 "before the build, with the estimate"),
      Param<P>{"density_scale", &P::densityScale}.in(0, 1000, true).means("multiplies the physical extinction of the fibers"),
  };
  return t;
}

const ParamTable<Irregularity>& irregularity() {
  using I = Irregularity;
  static const ParamTable<I> t = {
      Param<I>{"stitch_jitter", &I::stitchJitter}.in(0, 0.25).inUnit("stitches").means(
          "standard deviation of each stitch's displacement, in stitch widths and heights"),
      Param<I>{"row_jitter", &I::rowJitter}.in(0, 0.3).means(
          "standard deviation of each row's height as a fraction of the stitch height: uneven tension"),
      Param<I>{"seed", &I::seed}.means("seed of the displacements"),
  };
  return t;
}

const ParamTable<FiberObject>& relax() {
  using P = FiberObject;
  static const ParamTable<P> t = {
      Param<P>{"contact_radius_mm", &P::relaxContactRadiusMm}
          .in(0, 100, true)
          .inUnit("mm")
          .defaultShownAs("the yarn's")
          .means("relax with this radius at contacts instead of the yarn's (`\"relax\": true`)"),
  };
  return t;
}

const ParamTable<FiberObject::Stripe>& stripe() {
  using S = FiberObject::Stripe;
  static const ParamTable<S> t = {
      Param<S>{"rows", &S::rows}.in(1, 400).means("rows of this colour"),
      Param<S>{"albedo", &S::albedo}.in(0, 1).mustBeGiven().means("the single-scattering albedo of this stripe's fibers"),
  };
  return t;
}

const ParamTable<FiberObject::BtfLod>& btfLod() {
  using B = FiberObject::BtfLod;
  using M = B::Mode;
  static const ParamTable<B> t = {
      custom<B>("model", "string", "*required*")
          .means("the model folder (relative to the scene file; `btf.json`, `decoder.onnx`, `latents.npy`, as "
                 "training/latent exports them, e.g. models/btf/stockinette_smooth), whose tile must be this patch's "
                 "repeat (its stitch size, with the stripes' period)"),
      Param<B>{"lod", choiceOf<B, M>(&B::mode, {{"auto", M::Auto}, {"volume", M::Volume}, {"surface", M::Surface}})}.means(
          "`volume` or `surface` force one; `auto` draws the patch as the BTF surface where a pixel's footprint at the "
          "nearest point of the patch the camera sees is at least `switch_texels` of the BTF's texels, and as the volume "
          "where the camera is closer. The report line and the EXR's `knit:lod` say which was drawn and why"),
      Param<B>{"switch_texels", &B::switchTexels}.in(0, 1e6, true).inUnit("texels").means(
          "`auto`: the pixel footprint, in BTF texels, from which on the surface is drawn"),
  };
  return t;
}

const ParamTable<BtfSurfaceSpec>& btfSurface() {
  using B = BtfSurfaceSpec;
  static const ParamTable<B> t = {
      custom<B>("model", "string", "*required*").means("the neural BTF's model folder, as for `knit_patch`'s `btf`"),
      custom<B>("position_mm", "[x, y]", "[0, 0]").inUnit("mm").means("its lower left corner on the plane z = 0, where a tile starts"),
      custom<B>("stitches", "[columns, rows] integers in [1, 100000]", "[12, 12]")
          .inUnit("stitches")
          .means("its size, in the stitches of the BTF's tile (`tile_stitches` of btf.json)"),
  };
  return t;
}

}  // namespace scene_keys

std::vector<std::pair<std::string, std::string>> sceneFormatTables() {
  namespace k = scene_keys;
  auto join = [](ParamTable<FiberObject> a, const ParamTable<FiberObject>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  return {{"scene:camera", docTable(k::camera())},
          {"scene:film", docTable(k::film())},
          {"scene:integrator", docTable(k::integrator())},
          {"scene:sun", docTable(k::sun())},
          {"scene:environment", docTable(k::environment())},
          {"scene:sphere", docTable(k::sphere())},
          {"scene:knit_patch", docTable(join(k::knitPatch(), k::fiberCommon()))},
          {"scene:irregularity", docTable(k::irregularity())},
          {"scene:relax", docTable(k::relax())},
          {"scene:stripe", docTable(k::stripe())},
          {"scene:btf", docTable(k::btfLod())},
          {"scene:straight_yarn", docTable(join(k::straightYarn(), k::fiberCommon()))},
          {"scene:btf_surface", docTable(k::btfSurface())},
          {"scene:ground", docTable(k::ground())}};
}

}  // namespace knit
