# Image analysis of knitted fabric (knitscan's home): periodicity, alignment, template
# matching (BBSg, BBS, NCC, SAD), the stitch-grid ILP (GLPK), repeat detection, and the
# pipeline and its outputs, photos read with their size checked first.
add_library(knit_analysis STATIC periodicity.cpp alignment.cpp template_matching.cpp stitch_grid.cpp repeat.cpp
            scan.cpp scan_output.cpp photo_io.cpp templates_io.cpp auto_templates.cpp type_reading.cpp)
target_link_libraries(knit_analysis PUBLIC knit_core knit_stitch opencv_core PRIVATE opencv_imgproc opencv_imgcodecs glpk::glpk OpenImageIO::OpenImageIO
                      Threads::Threads)
# The best-buddy count's inner loop is most of a scan's time (perf: 73-75%); where the linker
# happened to place it, its speed moved by 10-18% between builds of unchanged code (the loop's
# alignment), so its loops are aligned to cache lines (docs/PERFORMANCE.md, knitscan).
set_source_files_properties(template_matching.cpp PROPERTIES COMPILE_OPTIONS "-O3;-falign-loops=64")
