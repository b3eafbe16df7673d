# Scenes: the scene file, the assembly of yarn, stitch geometry and voxels into the renderer's
# inputs, the BTF capture and the BTF surface's decoder, and the export to Mitsuba 3.
add_library(knit_scene STATIC scene.cpp scene_keys.cpp fiber_object.cpp mitsuba_export.cpp btf.cpp btf_surface.cpp)
target_link_libraries(knit_scene
  PUBLIC knit_render knit_volume knit_stitch knit_yarn knit_core Eigen3::Eigen
  PRIVATE knit_neural nlohmann_json::nlohmann_json)
