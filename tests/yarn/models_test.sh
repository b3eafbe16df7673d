#!/usr/bin/env bash
# The committed networks (models/yarn): knityarn infer with its default --models on a
# validation photo of the full dataset gives the outputs recorded when they were exported
# (1e-4), and a yarn that knityarn check accepts.
#   models_test.sh KNITYARN
set -euo pipefail
KY=$1
DATA=$(cd "$(dirname "$0")/../data/yarn" && pwd)
WORK=$(mktemp -d /tmp/knityarn-models.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
"$KY" infer "$DATA/val_0000.png" -o "$WORK/yarn.json" --outputs "$WORK/out.json" -q
"$KY" check "$WORK/yarn.json" >/dev/null || fail "knityarn check refused the inferred yarn"
/usr/bin/python3 - "$WORK/out.json" "$DATA/val_0000_outputs.json" <<'PY' || fail "outputs differ from the recorded ones"
import json, sys
got, want = (json.load(open(f)) for f in sys.argv[1:3])
assert set(got) == set(want), (sorted(got), sorted(want))
worst = max(abs(a - b) for k in got for a, b in zip(got[k], want[k]))
assert all(len(got[k]) == len(want[k]) for k in got)
assert worst <= 1e-4, worst
PY
echo "PASS: the committed networks give their recorded outputs and a valid yarn"
