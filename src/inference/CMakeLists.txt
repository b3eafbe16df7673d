# Inverse procedural modeling of yarns (Ch. 5.4-5.6): the synthetic dataset, the label table
# shared with the training, and inference through the exported networks.
add_library(knit_inference STATIC yarn_labels.cpp yarn_dataset.cpp yarn_inference.cpp)
target_link_libraries(knit_inference PUBLIC knit_yarn knit_core knit_analysis nlohmann_json::nlohmann_json
                      PRIVATE knit_scene knit_farm_run knit_neural opencv_imgcodecs opencv_imgproc)
