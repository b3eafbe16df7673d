# Knitting patterns, loop geometry, yarn centerlines and fiber deformation along them.
add_library(knit_stitch STATIC pattern.cpp pattern_io.cpp loops.cpp centerline.cpp stitch_mesh.cpp irregularity.cpp)
target_link_libraries(knit_stitch PUBLIC knit_yarn knit_core Eigen3::Eigen)
