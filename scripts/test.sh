#!/usr/bin/env bash
# Runs the whole test suite (unit, end-to-end and CLI tests), building what is missing first.
#   scripts/test.sh              the suite on the Release build (build/)
#   scripts/test.sh --sanitize   the suite again on an AddressSanitizer + UndefinedBehaviorSanitizer
#                                build (build-asan/; the farm's two kill-and-resume tests left
#                                out), then every fuzz harness for 20 s each (scripts/fuzz.sh);
#                                what CI runs after the first
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" = "--sanitize" ]; then
  ./scripts/setup.sh
  if [ ! -f build-asan/build.ninja ]; then
    # -O1 with assertions on: fast enough to run the suite, every check of the code active.
    cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE=-O1 \
      -DKNIT_SANITIZE=ON -DKNIT_BUILD_BENCH=OFF
  fi
  cmake --build build-asan
  # A leak, an invalid access or undefined behaviour ends the process with a report, so the
  # test that met it fails. Third-party singletons that live until exit are listed in
  # scripts/lsan.supp.
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1:detect_stack_use_after_return=0:strict_string_checks=1:fast_unwind_on_malloc=0"
  export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  # The two farm kill-and-resume tests are left out: their subject is processes killed under a
  # pool and under Slurm (the sanitizers would lengthen them by 10 minutes); the runner they
  # drive is tested under the sanitizers by farm_test.
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)" --timeout 1800 -E '^farm_(local|slurm)_kill_resume$'

  ./scripts/fuzz.sh 20
  exit 0
fi
./scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)"
