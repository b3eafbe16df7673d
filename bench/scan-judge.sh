#!/usr/bin/env bash
# knitscan judged on a set it was not developed on (docs/EVALUATION.md): the judgement set
# (knitbench generate --preset eval: ribs, welts, checks, named and random charts, counts that
# are not whole repeats) drawn with a new seed each run, then the default, the paper's strip
# count, the previous alignment, the proposed templates and NCC on it. The seed is printed;
# report it beside the development seeds.
#   bench/scan-judge.sh [--count N] [--seed S]       (defaults: 60 photos, the current time)
set -euo pipefail
cd "$(dirname "$0")/.."
count=60 seed=$(date +%s)
while [ $# -gt 0 ]; do
  case "$1" in
    --count) count=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    *) echo "scan-judge.sh: unknown argument $1 (expected --count N or --seed S)" >&2; exit 2 ;;
  esac
done
./scripts/build.sh
out=build/bench/knitbench/judge-$seed
echo "scan-judge.sh: judgement seed $seed, $count photos, in $out"
./build/tools/knitbench generate -o "$out" --preset eval --count "$count" --seed "$seed"
./build/tools/knitbench evaluate "$out" --ilp-time-limit 10 --configs bbsg,bbsg-map-read,bbsg-own-grid,bbsg-no-edge-lines,bbsg-paper-count,bbsg-profile-align,bbsg-auto-templates,ncc
