# The renderer: camera, lights, the phase-function family, the fiber medium, the integrator,
# the explicit-curve reference and image output. It knows no scene files, yarns or stitches
# (src/scene assembles those into its inputs).
add_library(knit_render STATIC phase/fiber_microflake.cpp phase/sggx.cpp integrator.cpp image_io.cpp fiber_curves.cpp
            fiber_bsdf.cpp)
target_link_libraries(knit_render
  PUBLIC knit_volume knit_core Eigen3::Eigen Threads::Threads
  PRIVATE OpenImageIO::OpenImageIO embree TBB::tbb)
