# Image analysis of knitted patches (knitscan's home): periodicity, and later template
# matching, the stitch-grid ILP and repeat detection.
add_library(knit_analysis STATIC periodicity.cpp)
target_link_libraries(knit_analysis PUBLIC knit_core PRIVATE opencv_core)
