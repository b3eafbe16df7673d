# Knitting patterns, loop geometry, yarn centerlines and fiber deformation along them, and the
# relaxation of yarn contacts (CGAL and Ceres stay inside contacts.cpp and relax.cpp).
add_library(knit_stitch STATIC pattern.cpp pattern_io.cpp loops.cpp centerline.cpp stitch_mesh.cpp irregularity.cpp
            contacts.cpp relax.cpp)
target_link_libraries(knit_stitch PUBLIC knit_yarn knit_core Eigen3::Eigen PRIVATE CGAL::CGAL Ceres::ceres)
