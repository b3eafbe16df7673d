# Small shared vocabulary of every module: deterministic RNG, input errors, progress
# callbacks, atomic file output, output paths checked against inputs, text inputs read with
# limits, validated JSON reading, memory budgets decided before the work.
add_library(knit_core STATIC atomic_file.cpp budget.cpp json_object.cpp npy.cpp output_paths.cpp text_file.cpp)
target_include_directories(knit_core PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_compile_features(knit_core PUBLIC cxx_std_17)
target_link_libraries(knit_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)
