# knitscan's evaluation: benchmark photos with ground truth (rendered by the forward path) and
# the accuracy measures of Sec. 5 of the paper.
# Charts (OpenCV only) are a library of their own, so that tools outside the evaluation draw them.
add_library(knit_chart STATIC chart.cpp)
target_link_libraries(knit_chart PUBLIC knit_core opencv_core PRIVATE opencv_imgproc opencv_imgcodecs)

add_library(knit_evaluation STATIC scan_case.cpp scan_metrics.cpp)
target_link_libraries(knit_evaluation PUBLIC knit_scene knit_analysis knit_chart opencv_core
                      PRIVATE opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
