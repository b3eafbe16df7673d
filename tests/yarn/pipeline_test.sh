#!/usr/bin/env bash
# knityarn infer on the networks of make_models.sh: the same outputs as PyTorch on the same photo
# (max abs difference <= 1e-4), a yarn file that knityarn check accepts and a side-by-side render;
# every kind of bad input is one line, exit 2, and writes nothing.
#   pipeline_test.sh KNITYARN OUTDIR
set -euo pipefail
KY=$1
OUT=$2
TRAIN=$(cd "$(dirname "$0")/../../training/yarn" && pwd)
WORK=$(mktemp -d /tmp/knityarn-infer.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
M=$OUT/models
PHOTO=$OUT/dataset/val/0000/photo.png

"$KY" infer "$PHOTO" --models "$M" -o "$WORK/yarn.json" --outputs "$WORK/cpp.json" --render "$WORK/side.png" --spp 1 -q
"$KY" check "$WORK/yarn.json" >/dev/null || fail "knityarn check refused the inferred yarn"
[[ -s $WORK/side.png ]] || fail "no side-by-side render"
for raw in reg_ae reg_latent reg_latent_ae; do  # the other raw networks' outputs
  "$KY" infer "$PHOTO" --models "$M" --raw $raw -o "$WORK/yarn_$raw.json" --outputs "$WORK/cpp_$raw.json" -q
done
/usr/bin/python3 "$TRAIN/predict.py" "$M" "$PHOTO" -o "$WORK/py.json"
/usr/bin/python3 "$(dirname "$0")/compare_outputs.py" "$WORK/py.json" "$WORK"/cpp*.json || fail "C++ (ONNX Runtime) and PyTorch outputs differ"
# The networks' scale, for a photo given at a finer one.
MM=$(/usr/bin/python3 -c "import json; print(json.load(open('$M/reg.json'))['input']['mm_per_pixel'])")

refused() {  # refused WHAT PATTERN ARGS...
  local what=$1 pattern=$2 rc=0
  shift 2
  "$KY" infer "$@" -q 2>"$WORK/err" >/dev/null || rc=$?
  [[ $rc == 2 ]] || fail "$what: exit $rc, expected 2 ($(cat "$WORK/err"))"
  [[ $(wc -l <"$WORK/err") == 1 ]] || fail "$what: expected one line: $(cat "$WORK/err")"
  grep -q -- "$pattern" "$WORK/err" || fail "$what: '$pattern' not in: $(cat "$WORK/err")"
  [[ ! -e $WORK/bad.json && ! -e $WORK/bad.png ]] || fail "$what: an output was written"
}
refused "a missing photo" "the photo does not exist" "$WORK/none.png" --models "$M" -o "$WORK/bad.json"
echo "not an image" >"$WORK/text.png"
refused "a photo that is not an image" "its first bytes are none of these" "$WORK/text.png" --models "$M" -o "$WORK/bad.json"
refused "a photo smaller than the crop" "expected at least" "$PHOTO" --mm-per-pixel "$(/usr/bin/python3 -c "print($MM / 4)")" --models "$M" -o "$WORK/bad.json"
refused "a missing models directory" "expected a directory of exported networks" "$PHOTO" --models "$WORK/none" -o "$WORK/bad.json"
mkdir "$WORK/empty"
refused "a directory without networks" "expected NAME.json + NAME.onnx" "$PHOTO" --models "$WORK/empty" -o "$WORK/bad.json"
mkdir "$WORK/m2" && cp "$M"/reg.* "$WORK/m2/"
/usr/bin/python3 - "$WORK/m2/reg.json" <<'PY'
import json, sys
e = json.load(open(sys.argv[1])); e["input"]["width"] += 8; json.dump(e, open(sys.argv[1], "w"))
PY
refused "a network whose input is not its description's" "the network takes" "$PHOTO" --models "$WORK/m2" -o "$WORK/bad.json"
cp "$M"/reg.* "$WORK/m2/"
rm "$WORK/m2/reg.onnx" && cp "$M/reg.json" "$WORK/m2/reg.onnx"
refused "a network file that is not ONNX" "reg.onnx" "$PHOTO" --models "$WORK/m2" -o "$WORK/bad.json"
refused "an unknown raw network" "expected a network of the models directory" "$PHOTO" --models "$M" --raw nope -o "$WORK/bad.json"
refused "an output that is not JSON" "expected a path ending in .json" "$PHOTO" --models "$M" -o "$WORK/bad.png"
refused "a render that is not PNG" "expected a path ending in .png" "$PHOTO" --models "$M" -o "$WORK/bad.json" --render "$WORK/bad.exr"
cp "$PHOTO" "$WORK/photo.png"
refused "the output on the photo" "refusing to overwrite an input" "$WORK/photo.png" --models "$M" -o "$WORK/bad.json" --render "$WORK/photo.png"
cmp -s "$PHOTO" "$WORK/photo.png" || fail "the photo was changed"
echo "PASS: knityarn infer matches PyTorch, writes a valid yarn and its render, refuses bad input"
