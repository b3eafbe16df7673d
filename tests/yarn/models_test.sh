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
/usr/bin/python3 "$(dirname "$0")/compare_outputs.py" "$DATA/val_0000_outputs.json" "$WORK/out.json" >/dev/null ||
  fail "outputs differ from the recorded ones"
echo "PASS: the committed networks give their recorded outputs and a valid yarn"
