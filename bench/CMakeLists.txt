# Stage timings of the forward path on the default scene (Google Benchmark).
add_executable(bench_stages bench_stages.cpp)
target_link_libraries(bench_stages PRIVATE knit_scene benchmark::benchmark)
target_compile_definitions(bench_stages PRIVATE KNIT_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")

add_executable(bench_yarn bench_yarn.cpp)
target_link_libraries(bench_yarn PRIVATE knit_yarn benchmark::benchmark)

add_executable(bench_layout bench_layout.cpp)
target_link_libraries(bench_layout PRIVATE knit_stitch benchmark::benchmark)

add_executable(bench_relax bench_relax.cpp)
target_link_libraries(bench_relax PRIVATE knit_stitch benchmark::benchmark)

add_executable(bench_lod bench_lod.cpp)
target_link_libraries(bench_lod PRIVATE knit_scene benchmark::benchmark)
target_compile_definitions(bench_lod PRIVATE KNIT_SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")

# Voxel size against error and time, against the explicit-curve reference (bench/curve-reference.sh).
add_executable(curve_reference curve_reference.cpp)
target_link_libraries(curve_reference PRIVATE knit_scene knit_evaluation CLI11::CLI11)
target_compile_definitions(curve_reference PRIVATE KNIT_BENCH_DIR="${CMAKE_SOURCE_DIR}/bench")

# Figures of docs/PERFORMANCE.md drawn from the CSVs of its tables.
add_executable(chart_csv chart_csv.cpp)
target_link_libraries(chart_csv PRIVATE knit_evaluation CLI11::CLI11)

# The build's memory estimate against what it used (bench/budget-estimate.sh).
add_executable(budget_estimate budget_estimate.cpp)
target_link_libraries(budget_estimate PRIVATE knit_scene)

# The BTF surface against the volume at several distances (bench/btf-lod.sh).
add_executable(btf_lod btf_lod.cpp)
target_link_libraries(btf_lod PRIVATE knit_scene knit_neural knit_evaluation CLI11::CLI11)

# The majorant grid's cell size against lookups, time and variance (docs/PERFORMANCE.md).
add_executable(majorant_grid majorant_grid.cpp)
target_link_libraries(majorant_grid PRIVATE knit_scene CLI11::CLI11)

# The fiber flakes' sampler against rejection from D: distribution and time (docs/PERFORMANCE.md).
add_executable(flake_sampling flake_sampling.cpp)
target_link_libraries(flake_sampling PRIVATE knit_render CLI11::CLI11)
