#!/usr/bin/env bash
# knitfarm's local pool: bad sweeps refused up front, a pool kill -9-ed mid-render leaves no
# temporaries and no false "done", resume finishes every job once, collect writes the index and
# a contact sheet of every render; knitbench's manifest through the pool gives the same photos
# as knitbench's own loop.
#   local_kill_resume_test.sh KNITFARM REPO_DIR KNITBENCH
set -euo pipefail
KNITFARM=$1
REPO=$2
KNITBENCH=$3
BASE=$REPO/tests/farm/base.json
WORK=$(mktemp -d /tmp/knitfarm-local-test.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
source "$REPO/tests/farm/common.sh"

# Bad input: exit 2, one line naming the key, no farm directory.
expect_refused() {  # expect_refused WHAT ARGS...
  local what=$1 rc=0
  shift
  "$KNITFARM" sweep "$BASE" "$@" -o "$WORK/bad" 2>"$WORK/err" || rc=$?
  [[ $rc == 2 ]] || fail "$what: exit $rc, expected 2"
  [[ $(wc -l <"$WORK/err") == 1 ]] || fail "$what: expected one line, got: $(cat "$WORK/err")"
  [[ ! -e $WORK/bad ]] || fail "$what: a farm directory was left"
  ls -A "$WORK" | grep -q '^\.bad' && fail "$what: a temporary folder was left"
  cat "$WORK/err"
}
expect_refused "unknown key" --vary '/objects/0/albdo=[1,1,1]'
grep -q '/objects/0/albdo' "$WORK/err" || fail "the unknown key is not named"
expect_refused "rejected value" --vary /integrator/spp=8,-1
grep -q '/integrator/spp' "$WORK/err" || fail "the rejected value's key is not named"
expect_refused "pointer into nothing" --vary /camera/lens/f=1
rc=0; "$KNITFARM" run "$WORK/none" 2>"$WORK/err" || rc=$?
[[ $rc == 2 ]] || fail "run on a missing farm: exit $rc"

"$KNITFARM" sweep "$BASE" --vary '/objects/0/albedo=[0.8,0.25,0.2],[0.2,0.6,0.8]' --vary /integrator/seed=1,2 -o "$WORK/farm" -q

# A missing Slurm is one line and exit 2, before anything is submitted.
rc=0; env PATH=/nonexistent "$KNITFARM" run "$WORK/farm" --backend slurm 2>"$WORK/err" || rc=$?
[[ $rc == 2 && $(wc -l <"$WORK/err") == 1 ]] || fail "run --backend slurm without Slurm: exit $rc: $(cat "$WORK/err")"
grep -q "sbatch is not on PATH" "$WORK/err" || fail "the missing sbatch is not named: $(cat "$WORK/err")"
[[ ! -e $WORK/farm/slurm && ! -e $WORK/farm/state ]] || fail "a refused run left files"

# Run the pool in the background and kill it (SIGKILL) while a job renders.
"$KNITFARM" run "$WORK/farm" --backend local -j 2 -q &
pool=$!
wait_rendering "$WORK/farm" 0000
kill -9 "$pool"
wait "$pool" 2>/dev/null || true
# The runners got SIGTERM from the kernel (their parent died) and stop their renders.
runners_left() { "$KNITFARM" status "$WORK/farm" | grep -q '^running'; }
wait_while 60 "runners still running after the pool was killed" runners_left
status=$("$KNITFARM" status "$WORK/farm")
echo "$status"
grep -q "^failed  0000 .*cancelled (SIGTERM)" <<<"$status" || fail "job 0000 is not reported as cancelled"
[[ -z $(find "$WORK/farm" -name '.*tmp*') ]] || fail "temporaries left after the kill: $(find "$WORK/farm" -name '.*tmp*')"
[[ ! -e $WORK/farm/renders/0000.exr ]] || fail "the killed job left an output"

"$KNITFARM" resume "$WORK/farm" -q
"$KNITFARM" status "$WORK/farm" | grep -q "4 done, 0 running, 0 failed, 0 pending" || fail "not every job is done after resume"
[[ $(ls "$WORK/farm/renders" | wc -l) == 8 ]] || fail "expected 8 outputs, got $(ls -A "$WORK/farm/renders")"
[[ -z $(find "$WORK/farm" -name '.*tmp*') ]] || fail "temporaries left after resume"
# A second resume finds nothing to do and runs nothing.
"$KNITFARM" resume "$WORK/farm" 2>"$WORK/err"
grep -q "nothing to run" "$WORK/err" || fail "a second resume ran something: $(cat "$WORK/err")"

# knitfarm cancel stops a running pool: its jobs record the cancel, run exits with 130.
slow_base "$BASE" "$WORK/slow.json"
"$KNITFARM" sweep "$WORK/slow.json" --vary /integrator/seed=7,8 -o "$WORK/cancel" -q
"$KNITFARM" run "$WORK/cancel" -j 2 -q &
pool=$!
wait_rendering "$WORK/cancel" 0000
rc=0; "$KNITFARM" run "$WORK/cancel" 2>"$WORK/err" || rc=$?
[[ $rc == 2 ]] && grep -q "a local pool (pid $pool) runs this farm" "$WORK/err" || fail "a second run beside a running pool: exit $rc: $(cat "$WORK/err")"
"$KNITFARM" cancel "$WORK/cancel" 2>"$WORK/err"
grep -q "and the local pool" "$WORK/err" || fail "cancel did not find the pool: $(cat "$WORK/err")"
rc=0; wait "$pool" || rc=$?
[[ $rc == 130 ]] || fail "the cancelled pool exited with $rc, expected 130"
"$KNITFARM" status "$WORK/cancel" | grep -q "^failed  0000 .*cancelled (SIGTERM)" || fail "job 0000 does not show the cancel"
[[ -z $(find "$WORK/cancel" -name '.*tmp*') && ! -e $WORK/cancel/local.json ]] || fail "cancel left temporaries or the pool record"

"$KNITFARM" collect "$WORK/farm" -q
[[ $(wc -l <"$WORK/farm/index.csv") == 5 ]] || fail "index.csv should have a header and 4 rows"
head -n1 "$WORK/farm/index.csv" | grep -q '^id,status,/integrator/seed,/objects/0/albedo,outputs,' || fail "index.csv header: $(head -n1 "$WORK/farm/index.csv")"
awk -F, 'NR > 1 && $2 != "done" { exit 1 }' "$WORK/farm/index.csv" || fail "index.csv has a job not done"
info=$(oiiotool --info "$WORK/farm/contact_sheet.png")
# 2 x 2 tiles of 256 px with 6 px margins, each with 3 label lines of 16 px.
grep -q '536 x  *632' <<<"$info" || fail "contact sheet size: $info"
# knitbench generate --manifest: the same cases through the farm as through its own loop.
"$KNITBENCH" generate -o "$WORK/bench_farm" --preset ci --count 2 --spp 2 --manifest -q
"$KNITFARM" run "$WORK/bench_farm" -j 2 -q
"$KNITFARM" status "$WORK/bench_farm" | grep -q "2 done, 0 running, 0 failed, 0 pending" || fail "knitbench's manifest did not run"
"$KNITBENCH" generate -o "$WORK/bench_loop" --preset ci --count 2 --spp 2 -q
for c in case_000 case_001; do
  for f in photo.png mask.png truth.json truth_overlay.png scene.json; do
    cmp "$WORK/bench_farm/$c/$f" "$WORK/bench_loop/$c/$f" || fail "$c/$f differs between the farm and knitbench's loop"
  done
done

echo "PASS: local pool killed mid-render, resumed, collected; knitbench's manifest as its loop"
