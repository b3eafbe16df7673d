# Scene description, the patch pipeline, phase functions, the integrator, image output.
add_library(knit_render STATIC scene.cpp fiber_object.cpp phase/fiber_microflake.cpp phase/sggx.cpp integrator.cpp image_io.cpp mitsuba_export.cpp
            fiber_curves.cpp fiber_bsdf.cpp btf.cpp btf_surface.cpp)
target_link_libraries(knit_render
  PUBLIC knit_volume knit_stitch knit_yarn knit_core Eigen3::Eigen Threads::Threads
  PRIVATE knit_neural nlohmann_json::nlohmann_json OpenImageIO::OpenImageIO embree)
