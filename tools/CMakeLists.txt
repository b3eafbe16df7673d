# One small main per command.
add_library(knit_cli STATIC progress_bar.cpp)
target_include_directories(knit_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(knitrender knitrender.cpp)
target_link_libraries(knitrender PRIVATE knit_scene knit_neural knit_cli CLI11::CLI11)

add_executable(knityarn knityarn.cpp)
target_link_libraries(knityarn PRIVATE knit_yarn knit_inference knit_cli CLI11::CLI11)
target_compile_definitions(knityarn PRIVATE KNIT_DEFAULT_YARN_MODELS="${PROJECT_SOURCE_DIR}/models/yarn")

add_executable(knitpattern knitpattern.cpp)
target_link_libraries(knitpattern PRIVATE knit_stitch CLI11::CLI11)

add_executable(knitscan knitscan.cpp)
target_link_libraries(knitscan PRIVATE knit_analysis knit_cli CLI11::CLI11 opencv_imgcodecs)

add_executable(knitbench knitbench.cpp)
target_link_libraries(knitbench PRIVATE knit_evaluation knit_farm_run knit_cli CLI11::CLI11 opencv_imgcodecs opencv_imgproc)

add_executable(knitfarm knitfarm.cpp)
target_link_libraries(knitfarm PRIVATE knit_farm knit_cli CLI11::CLI11)

# The runner of one job, kept light: it starts once per job on the pool or a Slurm node.
add_executable(knitfarm-task knitfarm_task.cpp)
target_link_libraries(knitfarm-task PRIVATE knit_farm_run CLI11::CLI11)
add_dependencies(knitfarm knitfarm-task)

add_executable(knitlatent knitlatent.cpp)
target_link_libraries(knitlatent PRIVATE knit_neural knit_chart knit_cli CLI11::CLI11)

# The key tables of docs/scene-format.md and docs/yarn-format.md, from the parsers' tables.
add_executable(knitdocs knitdocs.cpp)
target_link_libraries(knitdocs PRIVATE knit_scene knit_yarn knit_cli CLI11::CLI11)
