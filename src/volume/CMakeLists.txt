# Voxelization of fibers into sparse OpenVDB grids, their I/O and lookups.
add_library(knit_volume STATIC fiber_volume.cpp)
target_link_libraries(knit_volume PUBLIC knit_yarn knit_core Eigen3::Eigen PRIVATE OpenVDB::openvdb TBB::tbb)
