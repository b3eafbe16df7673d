# libFuzzer harnesses of every parser of user input (scripts/fuzz.sh runs each for N seconds
# from its committed seed corpus in fuzz/corpus/NAME). The contract they check: any input
# either parses or ends in knit::InputError; any other exception, a crash, a sanitizer report,
# a hang or a round trip that changes the pattern is a finding.
function(knit_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

knit_fuzzer(fuzz_scene knit_scene)
knit_fuzzer(fuzz_yarn knit_yarn)
knit_fuzzer(fuzz_pattern knit_stitch)
knit_fuzzer(fuzz_templates knit_analysis)
knit_fuzzer(fuzz_image knit_analysis opencv_core)
