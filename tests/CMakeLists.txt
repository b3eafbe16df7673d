include(GoogleTest)

# One GoogleTest executable per module, and end-to-end tests of the tools.
function(knit_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main)
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endfunction()

knit_test(param_table_test param_table_test.cpp)
target_link_libraries(param_table_test PRIVATE knit_core)

knit_test(yarn_test yarn_test.cpp)
target_link_libraries(yarn_test PRIVATE knit_yarn)

knit_test(stitch_test stitch_test.cpp)
target_link_libraries(stitch_test PRIVATE knit_stitch)

knit_test(volume_test volume_test.cpp)
target_link_libraries(volume_test PRIVATE knit_volume OpenVDB::openvdb)

knit_test(render_test render_test.cpp)
target_link_libraries(render_test PRIVATE knit_scene)

knit_test(btf_test btf_test.cpp)
target_link_libraries(btf_test PRIVATE knit_scene)
knit_test(btf_surface_test btf_surface_test.cpp)
target_link_libraries(btf_surface_test PRIVATE knit_scene knit_neural)
target_compile_definitions(btf_surface_test PRIVATE SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes")

knit_test(curves_test curves_test.cpp)
target_link_libraries(curves_test PRIVATE knit_scene)

knit_test(end_to_end_test end_to_end_test.cpp)
target_link_libraries(end_to_end_test PRIVATE knit_scene knit_analysis)

find_program(VDB_PRINT vdb_print)
if(NOT VDB_PRINT)
  message(FATAL_ERROR "knitwear: 'vdb_print' not found; install the Debian package 'libopenvdb-tools' (or run scripts/setup.sh)")
endif()

knit_test(cli_test cli_test.cpp)
target_compile_definitions(cli_test PRIVATE KNITRENDER_EXE="$<TARGET_FILE:knitrender>"
                                            KNITYARN_EXE="$<TARGET_FILE:knityarn>"
                                            KNITPATTERN_EXE="$<TARGET_FILE:knitpattern>"
                                            KNITSCAN_EXE="$<TARGET_FILE:knitscan>"
                                            KNITBENCH_EXE="$<TARGET_FILE:knitbench>"
                                            VDB_PRINT_EXE="${VDB_PRINT}"
                                            SCENES_DIR="${CMAKE_SOURCE_DIR}/scenes"
                                            TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
add_dependencies(cli_test knitrender knityarn knitpattern knitscan knitbench)
if(KNIT_SANITIZE)
  # AddressSanitizer's shadow memory does not fit an address-space limit (ulimit -v).
  target_compile_definitions(cli_test PRIVATE KNIT_SANITIZED=1)
else()
  # About 400 crafted inputs of every class (crashes, data loss, unbounded work, silently wrong
  # results, interrupts, leftovers, exit codes) against every tool, checked against the contract.
  add_test(NAME hostile_input COMMAND bash ${CMAKE_SOURCE_DIR}/bench/hostile.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(hostile_input PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
endif()
target_link_libraries(cli_test PRIVATE knit_scene opencv_imgcodecs opencv_core)

knit_test(yarn_model_test yarn_model_test.cpp)
target_link_libraries(yarn_model_test PRIVATE knit_yarn)

knit_test(pattern_io_test pattern_io_test.cpp)
target_link_libraries(pattern_io_test PRIVATE knit_stitch)

knit_test(transport_test transport_test.cpp)
target_link_libraries(transport_test PRIVATE knit_scene)

knit_test(analysis_test analysis_test.cpp)
target_link_libraries(analysis_test PRIVATE knit_analysis opencv_imgcodecs opencv_imgproc)

knit_test(regression_test regression_test.cpp)
target_link_libraries(regression_test PRIVATE knit_scene)

knit_test(evaluation_test evaluation_test.cpp)
target_link_libraries(evaluation_test PRIVATE knit_evaluation opencv_imgproc opencv_imgcodecs)

knit_test(farm_test farm_test.cpp)
target_link_libraries(farm_test PRIVATE knit_farm knit_scene)
target_compile_definitions(farm_test PRIVATE TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")

# knitfarm end to end: the local pool, and a real single-node Slurm cluster (needs root to start
# it; skipped otherwise), each with tasks killed mid-render and resumed.
add_test(NAME farm_local_kill_resume
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm/local_kill_resume_test.sh $<TARGET_FILE:knitfarm> ${CMAKE_SOURCE_DIR}
                 $<TARGET_FILE:knitbench>)
add_test(NAME farm_slurm_kill_resume
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm/slurm_kill_resume_test.sh $<TARGET_FILE:knitfarm> ${CMAKE_SOURCE_DIR})
set_tests_properties(farm_local_kill_resume farm_slurm_kill_resume PROPERTIES TIMEOUT 600)
set_tests_properties(farm_slurm_kill_resume PROPERTIES SKIP_RETURN_CODE 77 RESOURCE_LOCK slurm_cluster)
add_dependencies(farm_test knitfarm knitfarm-task knitrender knitbench)

# knitlatent: decoders exported to ONNX by Debian's python3-onnx (a fixture run before the tests).
set(LATENT_MODELS_DIR ${CMAKE_CURRENT_BINARY_DIR}/latent_models)
add_test(NAME latent_models COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/latent/make_decoders.py ${LATENT_MODELS_DIR})
set_tests_properties(latent_models PROPERTIES FIXTURES_SETUP latent_models)
add_executable(latent_test latent_test.cpp)
target_link_libraries(latent_test PRIVATE knit_neural knit_scene GTest::gtest_main)
target_compile_definitions(latent_test PRIVATE LATENT_MODELS_DIR="${LATENT_MODELS_DIR}")
gtest_discover_tests(latent_test WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} DISCOVERY_TIMEOUT 60
                     PROPERTIES FIXTURES_REQUIRED latent_models)
add_test(NAME latent_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/latent/cli_test.sh $<TARGET_FILE:knitlatent> ${LATENT_MODELS_DIR})
set_tests_properties(latent_cli PROPERTIES FIXTURES_REQUIRED latent_models)
add_dependencies(latent_test knitlatent)
# Algorithm 1 of Trunz et al. 2022 end to end on knitbench's CI photos (PyTorch, knitlatent).
add_test(NAME latent_algorithm1 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/latent/algorithm1_test.sh $<TARGET_FILE:knitbench>
         $<TARGET_FILE:knitlatent> ${CMAKE_CURRENT_BINARY_DIR}/latent_algorithm1)
set_tests_properties(latent_algorithm1 PROPERTIES TIMEOUT 600)
# The same on the neural BTF of knitrender's CI capture (training/latent/neuralbtf.py).
add_test(NAME latent_algorithm1_btf COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/latent/algorithm1_test.sh $<TARGET_FILE:knitbench>
         $<TARGET_FILE:knitlatent> ${CMAKE_CURRENT_BINARY_DIR}/latent_algorithm1_btf btf $<TARGET_FILE:knitrender>)
set_tests_properties(latent_algorithm1_btf PROPERTIES TIMEOUT 600 FIXTURES_SETUP neural_btf_models)
# The exported neural BTFs read back by the C++ side (src/neural/neural_btf.h).
add_executable(neural_btf_test neural_btf_test.cpp)
target_link_libraries(neural_btf_test PRIVATE knit_neural GTest::gtest_main)
target_compile_definitions(neural_btf_test PRIVATE NEURAL_BTF_RUN="${CMAKE_CURRENT_BINARY_DIR}/latent_algorithm1_btf/run"
                          MODELS_BTF_DIR="${CMAKE_SOURCE_DIR}/models/btf")
gtest_discover_tests(neural_btf_test WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} DISCOVERY_TIMEOUT 60
                     PROPERTIES FIXTURES_REQUIRED neural_btf_models)

# Yarn inference end to end: the CI dataset rendered, every network kind trained for two epochs
# and exported (a fixture), then knityarn infer against PyTorch, OpenCV's dnn and bad input.
set(YARN_PIPELINE_DIR ${CMAKE_CURRENT_BINARY_DIR}/yarn_pipeline)
add_test(NAME yarn_models COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/yarn/make_models.sh $<TARGET_FILE:knityarn> ${YARN_PIPELINE_DIR})
set_tests_properties(yarn_models PROPERTIES FIXTURES_SETUP yarn_models TIMEOUT 600)
add_test(NAME yarn_infer_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/yarn/pipeline_test.sh $<TARGET_FILE:knityarn> ${YARN_PIPELINE_DIR})
set_tests_properties(yarn_infer_cli PROPERTIES FIXTURES_REQUIRED yarn_models)
add_executable(yarn_inference_test yarn_inference_test.cpp)
target_link_libraries(yarn_inference_test PRIVATE knit_inference knit_neural knit_scene nlohmann_json::nlohmann_json
                      opencv_dnn opencv_imgcodecs opencv_imgproc GTest::gtest_main)
target_compile_definitions(yarn_inference_test PRIVATE YARN_PIPELINE_DIR="${YARN_PIPELINE_DIR}")
gtest_discover_tests(yarn_inference_test WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} DISCOVERY_TIMEOUT 60
                     PROPERTIES FIXTURES_REQUIRED yarn_models)
add_test(NAME yarn_models_committed COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/yarn/models_test.sh $<TARGET_FILE:knityarn>)

# docs/scene-format.md and docs/yarn-format.md hold the tables the parsers read by.
add_test(NAME docs_key_tables COMMAND $<TARGET_FILE:knitdocs> --check ${CMAKE_SOURCE_DIR}/docs)
