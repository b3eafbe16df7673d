#!/usr/bin/env bash
# knitlatent on the command line: a run writes its values and chart; bad input is one line with
# exit code 2 and writes nothing.
#   cli_test.sh KNITLATENT MODELS_DIR
set -euo pipefail
KL=$1
M=$2
WORK=$(mktemp -d /tmp/knitlatent-cli.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$KL" shapley "$M/mlp.onnx" "$M/mlp.npy" --method permutation --error 0.02 -o "$WORK/v.json" -q
[[ -s $WORK/v.json && -s $WORK/v.png ]] || fail "no values or chart"
grep -q '"order"' "$WORK/v.json" && grep -q '"converged": true' "$WORK/v.json" || fail "values: $(cat "$WORK/v.json")"

refused() {  # refused WHAT PATTERN ARGS...
  local what=$1 pattern=$2 rc=0
  shift 2
  "$KL" shapley "$@" 2>"$WORK/err" >/dev/null || rc=$?
  [[ $rc == 2 ]] || fail "$what: exit $rc, expected 2 ($(cat "$WORK/err"))"
  [[ $(wc -l <"$WORK/err") == 1 ]] || fail "$what: expected one line: $(cat "$WORK/err")"
  grep -q -- "$pattern" "$WORK/err" || fail "$what: '$pattern' not in: $(cat "$WORK/err")"
  [[ ! -e $WORK/bad.json && ! -e $WORK/bad.png ]] || fail "$what: an output was written"
}
refused "columns that do not fit the decoder" "expected \[batch, 8\]" "$M/mlp.onnx" "$M/linear_distinct.npy" -o "$WORK/bad.json"
cp "$M/mlp.json" "$WORK/notnpy.npy"
refused "a latent file that is not .npy" "expected a NumPy .npy file" "$M/mlp.onnx" "$WORK/notnpy.npy" -o "$WORK/bad.json"
refused "a decoder that is not ONNX" "expected an ONNX model" "$M/mlp.npy" "$M/mlp.npy" -o "$WORK/bad.json"
refused "an unknown method" "expected exact, permutation, stratified or layered" "$M/mlp.onnx" "$M/mlp.npy" --method kernel -o "$WORK/bad.json"
cp "$WORK/v.json" "$WORK/ref.json"
refused "the output on the reference" "refusing to overwrite an input" "$M/mlp.onnx" "$M/mlp.npy" -o "$WORK/ref.json" --reference "$WORK/ref.json" --chart "$WORK/bad.png"
cmp -s "$WORK/v.json" "$WORK/ref.json" || fail "the reference was changed"
refused "a chart that is not a PNG" "expected a path ending in .png" "$M/mlp.onnx" "$M/mlp.npy" -o "$WORK/bad.json" --chart "$WORK/bad.exr"
refused "a reference of another size" "expected 10 values" "$M/mlp.onnx" "$M/mlp.npy" -o "$WORK/bad.json" --reference "$M/linear_distinct.json"
echo "PASS: knitlatent writes values and chart, refuses bad input"
