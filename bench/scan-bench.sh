#!/usr/bin/env bash
# knitscan on an 800x800 photo rendered by knitrender from a known chart (bench/data/scan_800.json:
# the 6x4 chart of tests/data/knitscan, 40x32 px stitches), timed per stage by its report.
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/bench/scan
mkdir -p "$out"
[ -f "$out/photo800.png" ] || ./build/tools/knitrender bench/data/scan_800.json --spp 16 -q -o "$out/photo800.exr" --png "$out/photo800.png"
for method in bbsg bbs ncc sad; do
  /usr/bin/time -f "$method: %e s wall, %M kB peak" ./build/tools/knitscan "$out/photo800.png" \
    --templates knit:240,233,40,32 purl:120,233,40,32 --method "$method" -q -o "$out/$method" || true
  python3 -c "import json,sys; r=json.load(open('$out/$method/report.json')); print('  grid', r['grid']['cols'], 'x', r['grid']['rows'], 'repeat', r.get('repeat', {}).get('cols'), 'x', r.get('repeat', {}).get('rows'), 'corrected', len(r.get('repeat', {}).get('corrected_cells', [])), 'stages', {k: round(v, 2) for k, v in r['stage_seconds'].items()}, 'ilp', r['grid']['ilp']['variables'], 'vars', r['failure'] or '')"
done
