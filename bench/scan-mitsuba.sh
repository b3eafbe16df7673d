#!/usr/bin/env bash
# knitscan on photos that Mitsuba 3 renders: the judgement set's cases (knitbench generate
# --preset eval) exported with the SGGX phase function, rendered by Mitsuba's volpath
# (bench/mitsuba_photos.py), made into photos with the same sensor effects and truth as
# knitrender's, and evaluated. Resumes: a case with its linear.exr is not rendered again.
#   bench/scan-mitsuba.sh [--count N] [--seed S] [--spp N] [--configs LIST] [-o DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
count=10 seed=$(date +%s) spp=2 configs=bbsg out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --count) count=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --spp) spp=$2; shift 2 ;;
    --configs) configs=$2; shift 2 ;;
    -o) out=$2; shift 2 ;;
    *) echo "scan-mitsuba.sh: unknown argument $1 (expected --count, --seed, --spp, --configs, -o)" >&2; exit 2 ;;
  esac
done
out=${out:-build/scan-mitsuba-$seed}
./scripts/build.sh
source bench/mitsuba-venv.sh
echo "scan-mitsuba.sh: evaluation seed $seed, $count cases, $spp spp, in $out"
build/tools/knitbench generate -o "$out" --preset eval --count "$count" --seed "$seed" --spp "$spp" --export-mitsuba
"$MITSUBA_PYTHON" bench/mitsuba_photos.py "$out" --spp "$spp"
build/tools/knitbench generate -o "$out" --preset eval --count "$count" --seed "$seed" --spp "$spp"
build/tools/knitbench evaluate "$out" --configs "$configs"
