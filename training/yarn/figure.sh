#!/usr/bin/env bash
# The README's figure: the first validation yarns (not chosen), each as its voxel photo and its
# curve-reference photo above a render of the yarn knityarn infer reads from it. Reflectance is
# not inferred, so the renders take the validation scene's albedo and roughness: the figure
# compares geometry.
#   figure.sh DATASET MODELS OUT.png [COUNT]
set -euo pipefail
DATA=$1
MODELS=$2
OUT=$3
COUNT=${4:-3}
KY=$(cd "$(dirname "$0")/../.." && pwd)/build/tools/knityarn
WORK=$(mktemp -d /tmp/yarn-figure.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
sides=()
for i in $(seq 0 $((COUNT - 1))); do
  d=$DATA/val/$(printf %04d "$i")
  read -r r g b rough < <(/usr/bin/python3 -c "import json; o = json.load(open('$d/scene.json'))['objects'][0]; print(*o['albedo'], o['roughness'])")
  for photo in photo photo_curves; do
    "$KY" infer "$d/$photo.png" --models "$MODELS" -o "$WORK/$i-$photo.json" --render "$WORK/$i-$photo.png" --spp 16 \
      --albedo "$r" "$g" "$b" --roughness "$rough" -q
    sides+=("$WORK/$i-$photo.png")
  done
done
/usr/bin/python3 - "$OUT" "${sides[@]}" <<'PY'
import sys
from PIL import Image
out, files = sys.argv[1], sys.argv[2:]
ims = [Image.open(f).convert("RGB") for f in files]
w, h = ims[0].size
sheet = Image.new("RGB", (2 * w + 8, (len(ims) // 2) * (h + 8) - 8), "white")
for k, im in enumerate(ims):
    sheet.paste(im, ((k % 2) * (w + 8), (k // 2) * (h + 8)))
sheet.save(out)
PY
echo "figure.sh: wrote $OUT" >&2
