# Helpers of the knitfarm end-to-end tests (sourced).
fail() { echo "FAIL: $*" >&2; exit 1; }

# slow_base BASE OUT: BASE at 125x the samples (renders of minutes), for the cancel tests, so
# that the job they cancel is still rendering however slowly a loaded machine runs the
# commands between.
slow_base() { sed 's/"spp": 160/"spp": 20000/' "$1" >"$2"; grep -q '"spp": 20000' "$2" || fail "slow_base: no spp 160 in $1"; }

# wait_rendering FARMDIR ID: until job ID's log shows the render stage (mid-render, not written).
wait_rendering() {
  local end=$((SECONDS + 120)) log=$1/logs/$2.log
  until [[ -f $log ]] && grep -q '^render:' "$log"; do
    ((SECONDS < end)) || fail "job $2 never reached its render stage"
    sleep 0.1
  done
}

# wait_while SECONDS WHAT CMD...: sleep while CMD succeeds; fail after SECONDS.
wait_while() {
  local secs=$1 what=$2
  local end=$((SECONDS + secs))
  shift 2
  while "$@"; do
    ((SECONDS < end)) || fail "$what after $secs s"
    sleep 0.2
  done
}
