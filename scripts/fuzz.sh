#!/usr/bin/env bash
# Runs every libFuzzer harness (fuzz/) for SECONDS each from its committed seed corpus,
#   scripts/fuzz.sh [SECONDS] [HARNESS...]       (default 60 s, every harness)
# building them first with clang, AddressSanitizer and UndefinedBehaviorSanitizer in
# build-fuzz/. New inputs that reach new code go to build-fuzz/corpus/NAME (not the committed
# corpus); a finding is written as build-fuzz/findings/NAME/crash-* and ends the script with
# exit 1. A line per harness gives its executions and time. The mutations start from a fixed
# seed (FUZZ_SEED, default 1), so that the short run CI makes explores the same inputs each
# time; a longer campaign should set another.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
all=(fuzz_scene fuzz_yarn fuzz_pattern fuzz_templates fuzz_image)
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=("${all[@]}")
./scripts/setup.sh > /dev/null
if [ ! -f build-fuzz/build.ninja ]; then
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE=-O1 \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
    -DKNIT_SANITIZE=ON -DKNIT_FUZZ=ON -DKNIT_BUILD_TESTS=OFF -DKNIT_BUILD_BENCH=OFF
fi
cmake --build build-fuzz --target "${harnesses[@]}"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:fast_unwind_on_malloc=0"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
status=0
for h in "${harnesses[@]}"; do
  mkdir -p "build-fuzz/corpus/$h" "build-fuzz/findings/$h"
  log="build-fuzz/findings/$h/last.log"
  # -rss_limit_mb: a harness that grows past 2 GiB is a finding (the budget should have refused).
  if build-fuzz/fuzz/"$h" -max_total_time="$seconds" -seed="${FUZZ_SEED:-1}" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
       -dict=fuzz/dict/"${h#fuzz_}".dict -artifact_prefix="build-fuzz/findings/$h/" \
       "build-fuzz/corpus/$h" "fuzz/corpus/$h" > "$log" 2>&1; then
    result=ok
  else
    result=FINDING
    status=1
  fi
  runs=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$log" | tail -1 || true)
  echo "fuzz: $h: $result, ${runs:-see $log}"
  [ "$result" = ok ] || tail -40 "$log"
done
exit $status
