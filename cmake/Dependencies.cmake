# Finds every third-party dependency for real; a missing one stops configure with the
# Debian package that provides it (scripts/setup.sh installs them all).

macro(knit_require pkg debian)
  if(NOT ${pkg}_FOUND)
    message(FATAL_ERROR "knitwear: dependency '${pkg}' not found; install the Debian package '${debian}' (or run scripts/setup.sh)")
  endif()
endmacro()

# TBB before OpenVDB: FindOpenVDB defines TBB::tbb itself and a later find_package(TBB)
# from Ceres would clash with it.
find_package(TBB CONFIG QUIET)
knit_require(TBB libtbb-dev)

list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB /usr/lib/cmake/OpenVDB)
find_package(OpenVDB QUIET)
knit_require(OpenVDB "libopenvdb-dev libboost-iostreams-dev")

find_package(Eigen3 3.3 CONFIG QUIET)
knit_require(Eigen3 libeigen3-dev)

find_package(embree 3 CONFIG QUIET)
knit_require(embree libembree-dev)

find_package(OpenImageIO CONFIG QUIET)
knit_require(OpenImageIO "libopenimageio-dev python3-imath")

find_package(OpenEXR CONFIG QUIET)
knit_require(OpenEXR libopenexr-dev)

find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
knit_require(OpenCV libopencv-dev)

find_package(CGAL CONFIG QUIET)
knit_require(CGAL libcgal-dev)

find_package(Ceres CONFIG QUIET)
knit_require(Ceres libceres-dev)

# A library without a CMake config: its header and library found (under HINTS only, when
# given), an imported target made of them, and <name>_FOUND set.
function(knit_imported_library name target header library)
  cmake_parse_arguments(ARG "" "" "HINTS" ${ARGN})
  if(ARG_HINTS)
    find_path(${name}_INCLUDE_DIR ${header} HINTS ${ARG_HINTS} PATH_SUFFIXES include NO_DEFAULT_PATH)
    find_library(${name}_LIBRARY NAMES ${library} HINTS ${ARG_HINTS} PATH_SUFFIXES lib NO_DEFAULT_PATH)
  else()
    find_path(${name}_INCLUDE_DIR ${header})
    find_library(${name}_LIBRARY ${library})
  endif()
  if(${name}_INCLUDE_DIR AND ${name}_LIBRARY)
    set(${name}_FOUND TRUE PARENT_SCOPE)
    add_library(${target} UNKNOWN IMPORTED GLOBAL)
    set_target_properties(${target} PROPERTIES
      IMPORTED_LOCATION "${${name}_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${${name}_INCLUDE_DIR}")
  endif()
endfunction()

knit_imported_library(GLPK glpk::glpk glpk.h glpk)
knit_require(GLPK libglpk-dev)

# ONNX Runtime's C API (not packaged in bookworm): scripts/install-onnxruntime.sh puts the
# PyPI wheel's library and trixie's header into /opt/onnxruntime.
set(ONNXRUNTIME_ROOT "/opt/onnxruntime" CACHE PATH "ONNX Runtime prefix (include/, lib/)")
knit_imported_library(onnxruntime onnxruntime::onnxruntime onnxruntime_c_api.h onnxruntime HINTS ${ONNXRUNTIME_ROOT})
if(NOT onnxruntime_FOUND)
  message(FATAL_ERROR "knitwear: ONNX Runtime not found in ${ONNXRUNTIME_ROOT}; run scripts/install-onnxruntime.sh (scripts/setup.sh does)")
endif()

find_package(nlohmann_json 3 CONFIG QUIET)
knit_require(nlohmann_json nlohmann-json3-dev)

find_package(CLI11 CONFIG QUIET)
knit_require(CLI11 libcli11-dev)

find_package(Threads REQUIRED)

if(KNIT_BUILD_TESTS)
  find_package(GTest CONFIG QUIET)
  knit_require(GTest libgtest-dev)
endif()
if(KNIT_BUILD_BENCH)
  find_package(benchmark CONFIG QUIET)
  knit_require(benchmark libbenchmark-dev)
endif()
