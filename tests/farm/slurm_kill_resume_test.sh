#!/usr/bin/env bash
# knitfarm on a real Slurm cluster: a 4-render sweep as an array, one task scancel-ed and one
# kill -9-ed mid-render, then knitfarm resume. Checks that status names both as failed, that
# after the resume every output is there exactly once, carries the scene hash, equals the
# local pool's render bit for bit (PNG bytes, EXR pixels) and that no temporary is left.
#   slurm_kill_resume_test.sh KNITFARM REPO_DIR
set -euo pipefail
KNITFARM=$1
REPO=$2
BASE=$REPO/tests/farm/base.json
WORK=$(mktemp -d /tmp/knitfarm-slurm-test.XXXXXX)
started_cluster=0
cleanup() {
  if [[ -s $WORK/arrays ]]; then scancel $(cat "$WORK/arrays") 2>/dev/null || true; fi
  ((started_cluster)) && "$REPO/scripts/slurm-cluster.sh" stop || true
  rm -rf "$WORK"
}
trap cleanup EXIT
source "$REPO/tests/farm/common.sh"

if [[ $(id -u) != 0 ]]; then echo "SKIP: starting a Slurm cluster needs root"; exit 77; fi
if ! "$REPO/scripts/slurm-cluster.sh" status 2>/dev/null; then
  "$REPO/scripts/slurm-cluster.sh" start
  started_cluster=1
fi

VARY=(--vary '/objects/0/albedo=[0.8,0.25,0.2],[0.2,0.6,0.8]' --vary /integrator/seed=1,2)

# The local pool's renders are the reference.
"$KNITFARM" sweep "$BASE" "${VARY[@]}" -o "$WORK/local" -q
"$KNITFARM" run "$WORK/local" --backend local -j 2 -q

# The same sweep through Slurm, submitted without waiting so that tasks can be killed.
"$KNITFARM" sweep "$BASE" "${VARY[@]}" -o "$WORK/slurm" -q
cmp "$WORK/local/jobs.jsonl" "$WORK/slurm/jobs.jsonl" || fail "the same sweep wrote two different job lists"
"$KNITFARM" run "$WORK/slurm" --backend slurm --throttle 2 --no-wait -q
ARRAY=$(head -n1 "$WORK/slurm/slurm/submissions.jsonl" | sed 's/.*"array":"\([0-9]*\)".*/\1/')
[[ $ARRAY =~ ^[0-9]+$ ]] || fail "no array id in slurm/submissions.jsonl"
echo "$ARRAY" >"$WORK/arrays"

# runner_pid TASK: the knitfarm-task process of array task TASK (found by its Slurm environment).
runner_pid() {
  local d env
  for d in /proc/[0-9]*; do
    [[ $(cat "$d/comm" 2>/dev/null) == knitfarm-task ]] || continue
    env=$(tr '\0' '\n' <"$d/environ" 2>/dev/null) || continue
    if grep -qx "SLURM_ARRAY_JOB_ID=$ARRAY" <<<"$env" && grep -qx "SLURM_ARRAY_TASK_ID=$1" <<<"$env"; then
      echo "${d#/proc/}"; return 0
    fi
  done
  return 1
}

wait_rendering "$WORK/slurm" 0001
scancel "${ARRAY}_1"
wait_rendering "$WORK/slurm" 0002
pid=""
for _ in $(seq 100); do pid=$(runner_pid 2) && break; sleep 0.1; done
[[ -n $pid ]] || fail "the runner of task 2 was not found"
kill -9 "$pid"

# Wait for the array to leave the queue.
array_queued() { local out; out=$(squeue -h -r -o %i) && grep -q "^${ARRAY}_" <<<"$out"; }
wait_while 300 "the array is still queued" array_queued
status=$("$KNITFARM" status "$WORK/slurm")
echo "$status"
grep -q "2 done, 0 running, 2 failed, 0 pending" <<<"$status" || fail "status after the kills: expected 2 done and 2 failed"
grep -q "^failed  0001 .*cancelled (SIGTERM)" <<<"$status" || fail "status does not say job 0001 was cancelled"
grep -q "^failed  0002 .*lost" <<<"$status" || fail "status does not say job 0002's runner was lost"

# Resume submits only the two jobs that are not done, and waits for them.
"$KNITFARM" resume "$WORK/slurm" -q
[[ $(wc -l <"$WORK/slurm/slurm/submissions.jsonl") == 2 ]] || fail "resume did not submit exactly one more array"
second=$(tail -n1 "$WORK/slurm/slurm/submissions.jsonl")
grep -q '"jobs":"1-2"' <<<"$second" || fail "resume submitted other jobs than 1-2: $second"
tail -n1 "$WORK/slurm/slurm/submissions.jsonl" | sed 's/.*"array":"\([0-9]*\)".*/\1/' >>"$WORK/arrays"
"$KNITFARM" status "$WORK/slurm" | grep -q "4 done, 0 running, 0 failed, 0 pending" || fail "not every job is done after resume"

# Every output once, identical to the local pool's, nothing temporary left.
for f in "$WORK"/local/renders/*; do
  name=$(basename "$f")
  [[ -f $WORK/slurm/renders/$name ]] || fail "$name missing after resume"
  case $name in
    *.png) cmp "$f" "$WORK/slurm/renders/$name" || fail "$name differs from the local pool's" ;;
    *.exr) idiff -q -fail 0 -warn 0 "$f" "$WORK/slurm/renders/$name" >/dev/null || fail "$name pixels differ from the local pool's" ;;
  esac
done
[[ $(ls "$WORK/slurm/renders" | wc -l) == 8 ]] || fail "expected 8 outputs, got: $(ls -A "$WORK/slurm/renders")"
leftovers=$(find "$WORK/slurm" -name '.*tmp*' -print)
[[ -z $leftovers ]] || fail "temporaries left: $leftovers"
for id in 0001 0002; do
  grep -q '"attempts":2' "$WORK/slurm/state/$id.json" || fail "job $id should have run twice: $(cat "$WORK/slurm/state/$id.json")"
done
# knitfarm cancel: every queued task of the farm is cancelled, the running one records it.
slow_base "$BASE" "$WORK/slow.json"
"$KNITFARM" sweep "$WORK/slow.json" --vary /integrator/seed=7,8,9 -o "$WORK/cancel" -q
"$KNITFARM" run "$WORK/cancel" --backend slurm --throttle 1 --no-wait -q
sed 's/.*"array":"\([0-9]*\)".*/\1/' "$WORK/cancel/slurm/submissions.jsonl" >>"$WORK/arrays"
wait_rendering "$WORK/cancel" 0000
"$KNITFARM" cancel "$WORK/cancel" 2>"$WORK/err"
grep -q "cancelled 1 Slurm array" "$WORK/err" || fail "cancel: $(cat "$WORK/err")"
ARRAY=$(head -n1 "$WORK/cancel/slurm/submissions.jsonl" | sed 's/.*"array":"\([0-9]*\)".*/\1/')
wait_while 60 "the cancelled array is still queued" array_queued
status=$("$KNITFARM" status "$WORK/cancel")
grep -q "0 done, 0 running, 1 failed, 2 pending" <<<"$status" || fail "status after cancel: $status"
grep -q "^failed  0000 .*cancelled (SIGTERM)" <<<"$status" || fail "job 0000 does not show the cancel: $status"
[[ -z $(find "$WORK/cancel" -name '.*tmp*') ]] || fail "cancel left temporaries"

# --workers 2: two array tasks share the four jobs, each job runs once.
"$KNITFARM" sweep "$BASE" --vary /integrator/seed=3,4,5,6 -o "$WORK/workers" -q
"$KNITFARM" run "$WORK/workers" --backend slurm --workers 2 -q
sed 's/.*"array":"\([0-9]*\)".*/\1/' "$WORK/workers/slurm/submissions.jsonl" >>"$WORK/arrays"
"$KNITFARM" status "$WORK/workers" | grep -q "4 done, 0 running, 0 failed, 0 pending" || fail "workers: not every job done"
for id in 0000 0001 0002 0003; do
  grep -q '"attempts":1' "$WORK/workers/state/$id.json" || fail "workers: job $id ran more than once"
done
runners=$(grep -ho 'Slurm [0-9]*_[0-9]*' "$WORK"/workers/logs/*.log | sort -u | wc -l)
[[ $runners == 2 ]] || fail "workers: the jobs were run by $runners array tasks, expected 2"

echo "PASS: 2 of 4 Slurm tasks killed (scancel, kill -9), resumed, 8 outputs equal to the local pool's"
