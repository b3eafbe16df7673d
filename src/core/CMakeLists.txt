# Small shared vocabulary of every module: deterministic RNG, input errors, progress
# callbacks, atomic file output.
add_library(knit_core STATIC atomic_file.cpp)
target_include_directories(knit_core PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_compile_features(knit_core PUBLIC cxx_std_17)
