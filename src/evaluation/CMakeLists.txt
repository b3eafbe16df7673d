# knitscan's evaluation: benchmark photos with ground truth (rendered by the forward path) and
# the accuracy measures of Sec. 5 of the paper.
add_library(knit_evaluation STATIC scan_case.cpp scan_metrics.cpp chart.cpp)
target_link_libraries(knit_evaluation PUBLIC knit_render knit_analysis opencv_core
                      PRIVATE opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
