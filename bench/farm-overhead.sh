#!/usr/bin/env bash
# knitfarm's overhead, measured (docs/PERFORMANCE.md, "Batch farm"):
#   1. trivial tasks (each writes one small JSON file) through the local pool and through Slurm:
#      wall time from `knitfarm run` to every output done, per task; and the time to submit;
#   2. a render sweep (renders of about 10 s) through the local pool and Slurm, one job at a
#      time and as one group, against its renders run back to back by plain knitrender with
#      the same thread count, in rounds (the machines are noisy).
#   bench/farm-overhead.sh [--trivial "100 1000"] [--renders N] [--spp S] [--rounds R] [--skip-slurm]
# Needs root for the single-node Slurm cluster (scripts/slurm-cluster.sh), which it starts and
# stops if it was not running.
set -euo pipefail
cd "$(dirname "$0")/.."
TRIVIAL="100 1000"
RENDERS=4
SPP=1500
ROUNDS=2
SLURM=1
while (($#)); do
  case $1 in
    --trivial) TRIVIAL=$2; shift 2 ;;
    --renders) RENDERS=$2; shift 2 ;;
    --spp) SPP=$2; shift 2 ;;
    --rounds) ROUNDS=$2; shift 2 ;;
    --skip-slurm) SLURM=0; shift ;;
    *) echo "usage: $0 [--trivial \"100 1000\"] [--renders N] [--spp S] [--rounds R] [--skip-slurm]" >&2; exit 2 ;;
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
    for mode in "--group 1" "--group 10" "--workers 2"; do
      farm=$WORK/slurm$n-${mode// /}
      trivial_farm "$farm" "$n"
      # submit_s: the whole `knitfarm run --no-wait` (checks, the done scan, sbatch); then the
      # wall time until the queue is empty.
      t0=$(now); "$KF" run "$farm" --backend slurm $mode --no-wait -q; t1=$(now)
      while out=$(squeue -h -o %i) && [[ -n $out ]]; do sleep 0.1; done
      t2=$(now)
      submit=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
      "$KF" status "$farm" | grep -q "$n done" || { echo "slurm $n $mode: not all done" >&2; exit 1; }
      awk -v n="$n" -v m="$mode" -v a="$t0" -v s="$submit" -v c="$t2" \
        'BEGIN { printf "slurm %s,%d,%.2f,%.2f,%.4f\n", m, n, s, c - a, (c - a) / n }'
    done
  fi
done

echo "== render sweep: $RENDERS renders of tests/farm/base.json at $SPP spp, 2 threads each, one at a time, $ROUNDS rounds"
seeds=$(seq -s, 1 "$RENDERS")
sweep() { "$KF" sweep tests/farm/base.json --vary "/integrator/seed=$seeds" --vary "/integrator/spp=$SPP" -o "$1" -q; }
timed() { local t0 t1; t0=$(now); "$@"; t1=$(now); awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }'; }
# overhead of a farm run: its wall time less the sum of its jobs' command times (state/*.json),
# as a share of that sum; unlike a ratio of wall times, the renderer's own noise cancels.
jobs_seconds() { cat "$1"/state/*.json | sed 's/.*"seconds":\([0-9.e+-]*\).*/\1/' | awk '{ s += $1 } END { printf "%.2f", s }'; }
echo "round,mode,wall_s,ratio_to_back_to_back,jobs_s,overhead_s,overhead_share"
for ((r = 1; r <= ROUNDS; ++r)); do
  sweep "$WORK/b2b$r"
  b2b=$(timed bash -c 'for s in "$1"/scenes/*.json; do "$2" "$s" -o "$1/renders/$(basename "$s" .json).exr" --threads 2 --quiet; done' _ "$WORK/b2b$r" "$KR")
  echo "$r,back-to-back knitrender,$b2b,1.000,,,"
  row() {  # row MODE WALL FARMDIR
    awk -v r="$r" -v m="$1" -v w="$2" -v b="$b2b" -v j="$(jobs_seconds "$3")" \
      'BEGIN { printf "%d,%s,%.2f,%.3f,%.2f,%.2f,%.4f\n", r, m, w, w / b, j, w - j, (w - j) / j }'
  }
  sweep "$WORK/pool$r"
  row "local pool -j 1 --threads 2" "$(timed "$KF" run "$WORK/pool$r" -j 1 --threads 2 -q)" "$WORK/pool$r"
  if ((SLURM)); then
    sweep "$WORK/slurm$r"
    row "slurm --cpus-per-task 2" "$(timed "$KF" run "$WORK/slurm$r" --backend slurm --cpus-per-task 2 -q)" "$WORK/slurm$r"
    sweep "$WORK/workers$r"
    row "slurm --cpus-per-task 2 --workers 1" "$(timed "$KF" run "$WORK/workers$r" --backend slurm --cpus-per-task 2 --workers 1 -q)" "$WORK/workers$r"
    sweep "$WORK/group$r"
    row "slurm --cpus-per-task 2 --group $RENDERS" "$(timed "$KF" run "$WORK/group$r" --backend slurm --cpus-per-task 2 --group "$RENDERS" -q)" "$WORK/group$r"
    for f in "$WORK/pool$r"/renders/*.png; do
      for other in slurm workers group; do
        cmp "$f" "$WORK/$other$r/renders/$(basename "$f")" || { echo "$(basename "$f") differs ($other)" >&2; exit 1; }
      done
    done
  fi
done
echo "== the same renders two at a time, 1 thread each (overhead: wall less the jobs' time / 2)"
echo "mode,wall_s,jobs_s,overhead_s,overhead_share"
row2() {  # row2 MODE WALL FARMDIR
  awk -v m="$1" -v w="$2" -v j="$(jobs_seconds "$3")" 'BEGIN { printf "%s,%.2f,%.2f,%.2f,%.4f\n", m, w, j, w - j / 2, (w - j / 2) / (j / 2) }'
}
sweep "$WORK/pool2x"
row2 "local pool -j 2 --threads 1" "$(timed "$KF" run "$WORK/pool2x" -j 2 --threads 1 -q)" "$WORK/pool2x"
if ((SLURM)); then
  sweep "$WORK/slurm2x"
  row2 "slurm --cpus-per-task 1" "$(timed "$KF" run "$WORK/slurm2x" --backend slurm --cpus-per-task 1 -q)" "$WORK/slurm2x"
  sweep "$WORK/workers2x"
  row2 "slurm --cpus-per-task 1 --workers 2" "$(timed "$KF" run "$WORK/workers2x" --backend slurm --cpus-per-task 1 --workers 2 -q)" "$WORK/workers2x"
fi
"$KF" collect "$WORK/pool2x" -q
awk -F, 'NR > 1 { s += $7; n++ } END { printf "mean render time (knit:render_time_s) %.2f s a job\n", s / n }' "$WORK/pool2x/index.csv"
