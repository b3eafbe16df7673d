cmake_minimum_required(VERSION 3.18)
project(knitwear VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(KNIT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(KNIT_BUILD_BENCH "Build the Google Benchmark stage timings" ON)

include(cmake/Dependencies.cmake)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

add_subdirectory(src/core)
add_subdirectory(src/yarn)
add_subdirectory(src/stitch)
add_subdirectory(src/volume)
add_subdirectory(src/render)
add_subdirectory(src/analysis)
add_subdirectory(src/evaluation)
add_subdirectory(tools)

if(KNIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(KNIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
