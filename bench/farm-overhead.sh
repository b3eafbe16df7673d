#!/usr/bin/env bash
# knitfarm's overhead, measured (docs/PERFORMANCE.md, "Batch farm"):
#   1. trivial tasks (each writes one small JSON file) through the local pool and through Slurm:
#      wall time from `knitfarm run` to every output done, per task; and the time to submit;
#   2. a render sweep through the local pool and Slurm against its renders run back to back
#      by plain knitrender with the same thread count.
#   bench/farm-overhead.sh [--trivial "100 1000"] [--renders N] [--spp S] [--skip-slurm]
# Needs root for the single-node Slurm cluster (scripts/slurm-cluster.sh), which it starts and
# stops if it was not running.
set -euo pipefail
cd "$(dirname "$0")/.."
TRIVIAL="100 1000"
RENDERS=6
SPP=800
SLURM=1
while (($#)); do
  case $1 in
    --trivial) TRIVIAL=$2; shift 2 ;;
    --renders) RENDERS=$2; shift 2 ;;
    --spp) SPP=$2; shift 2 ;;
    --skip-slurm) SLURM=0; shift ;;
    *) echo "usage: $0 [--trivial \"100 1000\"] [--renders N] [--spp S] [--skip-slurm]" >&2; exit 2 ;;
  esac
done
./scripts/build.sh >/dev/null
KF=$PWD/build/tools/knitfarm
KR=$PWD/build/tools/knitrender
WORK=$(mktemp -d /tmp/knitfarm-bench.XXXXXX)
started=0
if ((SLURM)) && ! scripts/slurm-cluster.sh status 2>/dev/null; then scripts/slurm-cluster.sh start; started=1; fi
trap '((started)) && scripts/slurm-cluster.sh stop; rm -rf "$WORK"' EXIT
now() { date +%s.%N; }
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(uname -r)"

# trivial_farm DIR N: N jobs that each write out/ID.json carrying the hash the done check wants.
trivial_farm() {
  mkdir -p "$1/out"
  cat >"$1/write.sh" <<'EOF'
#!/bin/sh
echo '{"scene_hash": "0000000000000000"}' > "out/$1.json"
EOF
  awk -v n="$2" 'BEGIN { for (i = 0; i < n; ++i) {
    id = sprintf("%05d", i)
    printf "{\"id\":\"%s\",\"command\":[\"/bin/sh\",\"write.sh\",\"%s\"],\"outputs\":[\"out/%s.json\"],", id, id, id
    printf "\"hashed_outputs\":[\"out/%s.json\"],\"scene_hash\":\"0000000000000000\"}\n", id } }' >"$1/jobs.jsonl"
}

echo "== trivial tasks (2 at a time)"
echo "backend,tasks,submit_s,wall_s,per_task_s"
for n in $TRIVIAL; do
  trivial_farm "$WORK/local$n" "$n"
  t0=$(now); "$KF" run "$WORK/local$n" -j 2 -q; t1=$(now)
  "$KF" status "$WORK/local$n" | grep -q "$n done" || { echo "local $n: not all done" >&2; exit 1; }
  awk -v n="$n" -v a="$t0" -v b="$t1" 'BEGIN { printf "local,%d,0,%.2f,%.4f\n", n, b - a, (b - a) / n }'
  if ((SLURM)); then
    for group in 1 10; do
      trivial_farm "$WORK/slurm$n-$group" "$n"
      # submit_s: the whole `knitfarm run --no-wait` (checks, the done scan, sbatch); then the
      # wall time until the queue is empty.
      t0=$(now); "$KF" run "$WORK/slurm$n-$group" --backend slurm --group "$group" --no-wait -q; t1=$(now)
      while out=$(squeue -h -o %i) && [[ -n $out ]]; do sleep 0.1; done
      t2=$(now)
      submit=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
      "$KF" status "$WORK/slurm$n-$group" | grep -q "$n done" || { echo "slurm $n: not all done" >&2; exit 1; }
      awk -v n="$n" -v g="$group" -v a="$t0" -v s="$submit" -v c="$t2" \
        'BEGIN { printf "slurm --group %d,%d,%.2f,%.2f,%.4f\n", g, n, s, c - a, (c - a) / n }'
    done
  fi
done

echo "== render sweep: $RENDERS renders of tests/farm/base.json at $SPP spp, 2 threads each, one at a time"
seeds=$(seq -s, 1 "$RENDERS")
"$KF" sweep tests/farm/base.json --vary "/integrator/seed=$seeds" --vary "/integrator/spp=$SPP" -o "$WORK/b2b" -q
t0=$(now)
for s in "$WORK"/b2b/scenes/*.json; do "$KR" "$s" -o "$WORK/b2b/renders/$(basename "$s" .json).exr" --threads 2 --quiet; done
t1=$(now)
b2b=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
echo "mode,wall_s,ratio_to_back_to_back"
echo "back-to-back knitrender,$b2b,1.000"
"$KF" sweep tests/farm/base.json --vary "/integrator/seed=$seeds" --vary "/integrator/spp=$SPP" -o "$WORK/pool" -q
t0=$(now); "$KF" run "$WORK/pool" -j 1 --threads 2 -q; t1=$(now)
awk -v a="$t0" -v b="$t1" -v r="$b2b" 'BEGIN { printf "local pool -j 1 --threads 2,%.2f,%.3f\n", b - a, (b - a) / r }'
if ((SLURM)); then
  "$KF" sweep tests/farm/base.json --vary "/integrator/seed=$seeds" --vary "/integrator/spp=$SPP" -o "$WORK/slurm" -q
  t0=$(now); "$KF" run "$WORK/slurm" --backend slurm --cpus-per-task 2 -q; t1=$(now)
  awk -v a="$t0" -v b="$t1" -v r="$b2b" 'BEGIN { printf "slurm --cpus-per-task 2,%.2f,%.3f\n", b - a, (b - a) / r }'
  for f in "$WORK"/pool/renders/*.png; do cmp "$f" "$WORK/slurm/renders/$(basename "$f")" || { echo "$(basename "$f") differs" >&2; exit 1; }; done
fi
"$KF" collect "$WORK/pool" -q
awk -F, 'NR > 1 { s += $7; n++ } END { printf "mean render time (knit:render_time_s) %.2f s a job\n", s / n }' "$WORK/pool/index.csv"
