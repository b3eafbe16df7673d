#!/usr/bin/env bash
# Hostile input, as an adversarial user tries it: crafted inputs of every class against every
# tool, each run in a fresh folder under a 60 s limit, and checked against the README's
# contract: the exit code it should have (2 bad input, 3 no result, 130 interrupted, 0 done),
# one line on stderr when it refuses, no file left behind that it should not write, and its
# inputs unchanged. Prints one line per failure and a table per tool and class
# (docs/TESTING.md "Hostile input"):
#   bench/hostile.sh [BUILD_DIR]          (default build/; CTest runs it as hostile_input)
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BUILD="${1:-build}"
case "$BUILD" in /*) ;; *) BUILD="$ROOT/$BUILD" ;; esac
B="$BUILD/tools"
T=$(mktemp -d /tmp/knit-hostile.XXXXXX)
trap 'rm -rf "$T"' EXIT
LIMIT=60
declare -A TRIED PASS CRASH HANG BUDGET
FAILURES=0

# Fixtures every case starts from: a tiny scene, a yarn, a pattern in each form, a photo.
FIX="$T/fixtures"
mkdir -p "$FIX"
cp tests/data/tiny.json "$FIX/scene.json"
echo '{"ply_count": 2, "fibers_per_ply": 20, "seed": 4}' > "$FIX/yarn.json"
"$B/knitpattern" named seed --size 6 4 -o "$FIX/pattern.txt" 2> /dev/null
"$B/knitpattern" named seed --size 6 4 -o "$FIX/pattern.instructions.txt" 2> /dev/null
cp tests/data/knitscan/photo.png "$FIX/photo.png"
TPL="knit:240,225,40,32 purl:120,225,40,32"

# check TOOL CLASS EXPECT ALLOWED 'COMMAND': runs COMMAND (bash, in a fresh copy of the
# fixtures) and checks it; ALLOWED is a regex of the new files a success may leave.
check() {
  local tool=$1 class=$2 expect=$3 allowed=$4 cmd=$5 setup=""
  # "SETUP ;; COMMAND": what SETUP writes are inputs, not leftovers.
  case "$cmd" in *" ;; "*) setup=${cmd%% ;; *}; cmd=${cmd#* ;; } ;; esac
  local w="$T/case"
  rm -rf "$w"
  cp -r "$FIX" "$w"
  [ -z "$setup" ] || (cd "$w" && bash -c "$setup" > /dev/null 2>&1)
  (cd "$w" && find . -type f -exec md5sum {} + | sort > "$T/before")
  (cd "$w" && find . -mindepth 1 | sed 's|^\./||' | sort > "$T/before-paths")
  local start rc
  start=$(date +%s.%N)
  (cd "$w" && B="$B" TPL="$TPL" timeout -s KILL "$LIMIT" bash -c "$cmd" > "$T/out" 2> "$T/err")
  rc=$?
  local took
  took=$(echo "$(date +%s.%N) - $start" | bc)
  local key="$tool|$class"
  TRIED[$key]=$(( ${TRIED[$key]:-0} + 1 ))
  local why=""
  if [ "$rc" -eq 137 ]; then
    HANG[$key]=$(( ${HANG[$key]:-0} + 1 )); why="no exit within ${LIMIT} s"
  elif [ "$rc" -ge 128 ] && [ "$rc" -ne 130 ] || [ "$rc" -eq 134 ] || grep -q "terminate called\|Segmentation\|AddressSanitizer\|runtime error" "$T/err"; then
    CRASH[$key]=$(( ${CRASH[$key]:-0} + 1 )); why="crashed (exit $rc)"
  elif [ "$expect" -eq 99 ] && [ "$rc" -ne 0 ] && [ "$rc" -ne 2 ]; then
    why="exit $rc, expected 0 or 2"
  elif [ "$expect" -ne 99 ] && [ "$rc" -ne "$expect" ]; then
    why="exit $rc, expected $expect"
  elif [ "$rc" -ne 0 ] && [ "$(grep -vc '^$' "$T/err")" -ne 1 ]; then
    why="$(grep -vc '^$' "$T/err") lines on stderr, expected one"
  fi
  grep -q "memory budget" "$T/err" && BUDGET[$key]=$(( ${BUDGET[$key]:-0} + 1 ))
  # Inputs unchanged, and nothing new but what a success may write.
  (cd "$w" && find . -type f -exec md5sum {} + | sort > "$T/after")
  local changed new
  changed=$(join -j 2 <(awk '{print $1, $2}' "$T/before" | sort -k2) <(awk '{print $1, $2}' "$T/after" | sort -k2) | awk '$2 != $3 {print $1}')
  new=$( (cd "$w" && find . -mindepth 1 | sed 's|^\./||' | sort) | comm -23 - "$T/before-paths")
  [ -n "$changed" ] && [ -z "$why" ] && why="changed its input: $changed"
  if [ -z "$why" ] && [ -n "$new" ] && [ "$rc" -eq 2 ]; then
    why="refused but left $(echo "$new" | tr '\n' ' ')"
  elif [ -z "$why" ] && [ -n "$new" ]; then
    # A success, and knitscan's exit 3 (its report.json), may leave what ALLOWED names.
    if [ -z "$allowed" ] || echo "$new" | grep -qvE "^($allowed)$"; then why="left $(echo "$new" | tr '\n' ' ')"; fi
  fi
  if [ -z "$why" ]; then
    PASS[$key]=$(( ${PASS[$key]:-0} + 1 ))
  else
    FAILURES=$((FAILURES + 1))
    printf 'FAIL %-11s %-13s %s (%.1f s): %s\n     %s\n' "$tool" "$class" "$why" "$took" "$cmd" "$(head -c 300 "$T/err" | tr '\n' ' ')"
  fi
}

# signal TOOL CLASS SIG AFTER 'COMMAND': starts COMMAND, sends SIG after AFTER seconds and
# expects exit 130 within a second, nothing left behind.
# Whether process $1 catches signal $2 (its bit in /proc/PID/status SigCgt): before a tool has
# installed its handler (while its libraries load, seconds on a loaded machine) a signal's
# default action ends it without its message, which is not what these inputs test.
catches() {
  local mask num
  mask=$(awk '/^SigCgt:/ {print $2}' "/proc/$1/status" 2>/dev/null) || return 1
  [ -n "$mask" ] || return 1
  num=$(kill -l "$2")
  (( (0x$mask >> (num - 1)) & 1 ))
}
export -f catches

signal() {
  local tool=$1 class=$2 sig=$3 after=$4 cmd=$5 setup=""
  case "$cmd" in *" ;; "*) setup="${cmd%% ;; *} ;; "; cmd=${cmd#* ;; } ;; esac
  check "$tool" "$class" 130 "" "$setup( $cmd ) & pid=\$!; for i in \$(seq 200); do catches \$pid $sig && break; sleep 0.05; done; \
    sleep $after; kill -$sig \$pid; t0=\$(date +%s.%N); wait \$pid; rc=\$?; \
    [ \$(echo \"\$(date +%s.%N) - \$t0 < 1.0\" | bc) = 1 ] || { echo 'took more than 1 s to stop' >&2; exit 9; }; exit \$rc"
}

big() { python3 -c "import sys; sys.stdout.write($1)"; }
export -f big

for R in knitrender knityarn knitpattern knitscan knitbench; do :; done
# ---- crashes ---------------------------------------------------------------------------
check knitrender crash 2 "" "big \"'['*100000\" > deep.json ;; \$B/knitrender deep.json -q -o o.exr"
check knityarn crash 2 "" "big \"'{\\\"a\\\":'*50000\" > deep.json ;; \$B/knityarn check deep.json"
check knitpattern crash 2 "" "big \"'['*100000\" > deep.json ;; \$B/knitpattern convert deep.json o.txt"
check knitscan crash 2 "" "big \"'{\\\"templates\\\":'+'['*100000\" > t.json ;; \$B/knitscan photo.png --templates-file t.json -q -o out"
check knitrender crash 0 "o\.exr|o\.png" "ulimit -v 3000000; \$B/knitrender scene.json -q --threads 1024 -o o.exr"
check knitscan crash 0 "out|out/.*" "ulimit -v 3000000; \$B/knitscan photo.png --templates \$TPL --threads 1024 -q -o out"
check knitscan crash 2 "" "\$B/knitscan photo.png --templates knit:\$(big \"'1'*100000\"),1,1,1 -q -o out"
check knitpattern crash 2 "" "printf '# -|\\n2\\n' > p.txt ;; \$B/knitpattern convert p.txt o.json"
check knitrender crash 2 "" "printf '\\xff\\xfe{\"camera\": 1}' > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitbench crash 2 "" "mkdir -p d/case_000; big \"'['*100000\" > d/case_000/truth.json; cp photo.png d/case_000/ ;; \$B/knitbench evaluate d -q"
# ---- data loss -------------------------------------------------------------------------
check knitrender data-loss 2 "" "\$B/knitrender scene.json -q --png scene.json"
check knitrender data-loss 2 "" "\$B/knitrender scene.json -q -o scene.json"
check knitrender data-loss 2 "" "ln -s scene.json link.png ;; \$B/knitrender scene.json -q --png link.png"
check knitrender data-loss 2 "" "ln scene.json hard.png ;; \$B/knitrender scene.json -q --png hard.png"
check knitrender data-loss 2 "" "\$B/knitrender scene.json -q --png out.exr -o out.exr"
check knitrender data-loss 2 "" "\$B/knitrender scene.json -q --save-vdb o.exr"
check knitrender data-loss 2 "" "\$B/knitrender scene.json -q --png o.exr"
check knityarn data-loss 2 "" "\$B/knityarn generate yarn.json -o yarn.json"
check knityarn data-loss 2 "" "ln -s yarn.json y.bcc ;; \$B/knityarn generate yarn.json -o y.bcc"
check knitpattern data-loss 2 "" "\$B/knitpattern convert pattern.txt pattern.txt"
check knitpattern data-loss 2 "" "ln pattern.txt p2.txt ;; \$B/knitpattern convert pattern.txt p2.txt"
check knitscan data-loss 2 "" "mkdir out; mv photo.png out/chart.png ;; \$B/knitscan out/chart.png --templates \$TPL -q -o out"
check knitscan data-loss 2 "" "\$B/knitscan photo.png --templates \$TPL -q -o photo.png"
# ---- unbounded work --------------------------------------------------------------------
check knitrender unbounded 2 "" "\$B/knitrender /dev/zero -q -o o.exr"
check knitrender unbounded 2 "" "mkfifo f.json ;; \$B/knitrender f.json -q -o o.exr"
check knitrender unbounded 2 "" "sed 's/\"voxel_size_mm\": 0.25/\"voxel_size_mm\": 0.005/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender unbounded 2 "" "sed 's/\[64, 64\]/[16384, 16384]/' scene.json > s.json ;; \$B/knitrender s.json -q --max-memory 2G -o o.exr"
check knitrender unbounded 2 "" "sed 's/\"voxel_size_mm\": 0.25/\"voxel_size_mm\": 0.01/; s/\[6, 4\]/[400, 400]/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender unbounded 0 "o\.exr|o\.png" "sed 's/\"voxel_size_mm\": 0.25/\"voxel_size_mm\": \"auto\"/; s/\[64, 64\]/[256, 256]/' scene.json > s.json ;; \$B/knitrender s.json -q --max-memory 40M -o o.exr"
check knitrender unbounded 2 "" "\$B/knitrender scene.json -q --curves --max-memory 1M -o o.exr"
# BTF captures (knitrender --btf SPEC.json): the spec's outputs never overwrite it or its
# scene, a spec that is not one is refused with its pointer, the arrays are budgeted.
check knitrender data-loss 2 "" "echo '{\"scene\": \"scene.json\"}' > b.json ;; \$B/knitrender --btf b.json -q -o scene.npy --png scene.json"
check knitrender data-loss 2 "" "echo '{\"scene\": \"scene.json\"}' > b.json ;; \$B/knitrender --btf b.json -q -o b.npy --variance b.npy"
check knitrender data-loss 2 "" "echo '{\"scene\": \"scene.json\"}' > b.json ;; \$B/knitrender --btf b.json -q -o b.exr --png b.json"
check knitrender crash 2 "" "echo '[]' > b.json ;; \$B/knitrender --btf b.json -q"
check knitrender crash 2 "" "echo '{\"scene\": \"b.json\"}' > b.json ;; \$B/knitrender --btf b.json -q"
check knitrender crash 2 "" "echo '{\"scene\": \".\"}' > b.json ;; \$B/knitrender --btf b.json -q"
check knitrender silent 2 "" "echo '{\"scene\": \"scene.json\", \"spp\": 0}' > b.json ;; \$B/knitrender --btf b.json -q"
check knitrender silent 2 "" "echo '{\"scene\": \"scene.json\", \"directions\": {\"fibonacci\": 3, \"max_theta_deg\": 90}}' > b.json ;; \$B/knitrender --btf b.json -q"
check knitrender unbounded 2 "" "echo '{\"scene\": \"scene.json\", \"texels\": 512, \"spp\": 1}' > b.json ;; \$B/knitrender --btf b.json -q"
check knitrender silent 0 "b\\.npy|b\\.npy\\.json|b\\.png" "echo '{\"scene\": \"scene.json\", \"directions\": {\"fibonacci\": 2}, \"texels\": 4, \"spp\": 1}' > b.json ;; \$B/knitrender --btf b.json -q"
# Neural BTF surfaces (a knit_patch's btf key, btf_surface objects): a model folder that is
# not one, a tile of another material, an unknown level of detail, a decoder that is not ONNX.
M="$ROOT/models/btf/stockinette_smooth"
edit() { echo "python3 -c \"import json; s = json.load(open('scene.json')); $1; json.dump(s, open('scene.json', 'w'))\""; }
check knitrender silent 2 "" "$(edit "s['objects'][0]['btf'] = {'model': 'nowhere'}") ;; \$B/knitrender scene.json -q"
check knitrender silent 2 "" "$(edit "s['objects'][0]['btf'] = {'model': '$M', 'lod': 'far'}") ;; \$B/knitrender scene.json -q"
check knitrender silent 2 "" "$(edit "s['objects'][0]['stitch_width_mm'] = 4.0; s['objects'][0]['btf'] = {'model': '$M', 'lod': 'surface'}") ;; \$B/knitrender scene.json -q"
check knitrender crash 2 "" "mkdir m && cp $M/btf.json $M/latents.npy m/ && echo junk > m/decoder.onnx && $(edit "s['objects'].append({'type': 'btf_surface', 'model': 'm'})") ;; \$B/knitrender scene.json -q"
check knitrender silent 2 "" "$(edit "s['objects'].append({'type': 'btf_surface', 'model': '$M', 'stitches': [0, 3]})") ;; \$B/knitrender scene.json -q"
check knitrender silent 2 "" "$(edit "s['objects'].append({'type': 'btf_surface', 'model': '$M'})") ;; \$B/knitrender scene.json -q --curves"
check knitrender silent 0 "o\\.exr|o\\.png" "$(edit "s['objects'].append({'type': 'btf_surface', 'model': '$M', 'position_mm': [30, 0], 'stitches': [4, 4]})") ;; \$B/knitrender scene.json -q -o o.exr"
check knityarn unbounded 2 "" "\$B/knityarn generate /dev/zero -o o.bcc"
check knityarn unbounded 2 "" "mkfifo f.json ;; \$B/knityarn generate f.json -o o.bcc"
check knityarn unbounded 2 "" "\$B/knityarn generate yarn.json --length 1e6 -o o.bcc"
check knityarn unbounded 2 "" "\$B/knityarn generate yarn.json --length 10000 --max-memory 100M -o o.obj"
check knitpattern unbounded 2 "" "\$B/knitpattern convert /dev/zero o.json"
check knitpattern unbounded 2 "" "printf 'Cast on 1000000000 sts.\\nRow 1 (RS): k1000000000.\\n' > p.instructions.txt ;; \$B/knitpattern convert p.instructions.txt o.json"
check knitpattern unbounded 2 "" "\$B/knitpattern named seed --size 4096 4096 --max-memory 1G -o o.svg"
check knitscan unbounded 2 "" "/usr/bin/python3 -c \"
import zlib,struct
def c(t,d): return struct.pack('>I',len(d))+t+d+struct.pack('>I',zlib.crc32(t+d)&0xffffffff)
open('big.png','wb').write(b'\\x89PNG\\r\\n\\x1a\\n'+c(b'IHDR',struct.pack('>IIBBBBB',20000,20000,8,2,0,0,0))+c(b'IDAT',zlib.compress(b'\\0'*(60001*200)))+c(b'IEND',b''))\" ;; \$B/knitscan big.png --templates \$TPL -q -o out"
check knitscan unbounded 2 "" "\$B/knitscan /dev/zero --templates \$TPL -q -o out"
check knitscan unbounded 2 "" "\$B/knitscan photo.png --templates \$TPL --scale 4 --max-memory 200M -q -o out"
check knitbench unbounded 2 "" "\$B/knitbench generate -o d --count 100000 --max-memory 1M -q"
# ---- silently wrong --------------------------------------------------------------------
check knitrender silent 2 "" "sed 's/\[64, 64\]/[4294967360, 64]/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender silent 2 "" "sed 's/\"seed\": 5/\"seed\": 18446744073709551616/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender silent 2 "" "sed 's/\"seed\": 5/\"seed\": -1/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender silent 2 "" "sed 's/\"spp\": 4/\"spp\": 4, \"spp\": 0/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender silent 2 "" "sed 's/{ \"type\": \"ground\"/{ \"type\": \"ground\", \"height_mm\": -3 }, { \"type\": \"ground\"/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender silent 0 "o\.exr|o\.png" "\$B/knitrender scene.json -q --spp 010 -o o.exr && oiiotool --info -v o.exr | grep -q 'knit:spp: \"10\"'"
check knitrender silent 2 "" "\$B/knitrender scene.json -q --seed -1 -o o.exr"
check knitrender silent 2 "" "sed 's/\"fov_deg\": 22.0/\"fov_deg\": 1e400/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knityarn silent 2 "" "\$B/knityarn generate yarn.json --length nan -o o.bcc"
check knityarn silent 2 "" "echo '{\"ply_count\": 4294967298}' > y.json ;; \$B/knityarn generate y.json -o o.bcc"
check knityarn silent 2 "" "\$B/knityarn sample --seed 0x10 -n 2 -o d"
check knitpattern silent 2 "" "printf 'Cast on 4 sts.\\nRow 1 (RS): k99999999999.\\n' > p.instructions.txt ;; \$B/knitpattern convert p.instructions.txt o.json"
check knitpattern silent 2 "" "echo '{\"chart\": [\"KP\"], \"chart\": [\"PP\"]}' > p.json ;; \$B/knitpattern convert p.json o.txt"
check knitscan silent 3 "out|out/report\.json" "/usr/bin/python3 -c \"from PIL import Image; Image.new('RGB',(300,200),(128,128,128)).save('flat.png')\" ;; \$B/knitscan flat.png --templates knit:10,10,40,32 purl:100,10,40,32 -q -o out"
check knitscan silent 3 "out|out/report\.json" "/usr/bin/python3 -c \"
import numpy as np; from PIL import Image
Image.fromarray(np.random.default_rng(5).integers(0,256,(300,400,3),dtype=np.uint8)).save('noise.png')\" ;; \$B/knitscan noise.png --templates knit:10,10,40,32 purl:100,10,40,32 -q -o out"
check knitscan silent 3 "out|out/report\.json" "/usr/bin/python3 -c \"
import numpy as np; from PIL import Image
Image.fromarray((128+np.random.default_rng(6).normal(0,25,(360,480))).clip(0,255).astype(np.uint8)).save('noise.png')\" ;; \$B/knitscan noise.png --templates \$TPL -q -o out"
check knitscan silent 3 "out|out/report\.json" "\$B/knitscan photo.png --templates knit:240,225,40,32 purl:240,225,40,32 -q -o out"
check knitscan silent 2 "" "\$B/knitscan photo.png --templates knit:240,225,40,32 cable:120,225,40,32 -q -o out"
check knitscan silent 2 "" "\$B/knitscan photo.png --templates knit:99999999999,1,40,40 purl:1,1,40,40 -q -o out"
# Every number a scene or yarn file holds, given values at and past every edge: each either
# renders or is refused with one line (expect 99: exit 0 or 2).
values=(-1 0 1 -0.0 1e-320 1e308 1e400 -1e400 4294967296 18446744073709551615 9223372036854775808 2.5 '"x"' null '[]' '{}' true)
for key in '"spp": 4' '"max_depth": 16' '"seed": 5' '"fov_deg": 22.0' '"voxel_size_mm": 0.25' '"height_mm": -3.0' '"stitch_width_mm": 3.6' \
           '"fibers_per_ply": 20' '"seed": 2'; do
  name=${key%%:*}
  for v in "${values[@]}"; do
    check knitrender numbers 99 "o\.exr|o\.png" "python3 -c 'import sys; t=open(\"scene.json\").read(); sys.stdout.write(t.replace(sys.argv[1], sys.argv[2], 1))' '$key' '$name: $v' > s.json ;; \
      \$B/knitrender s.json -q --spp 1 -o o.exr"
  done
done
for key in ply_count fibers_per_ply fiber_radius_x_mm fiber_pitch_mm ply_radius_x_mm ply_pitch_mm flyaway_loop_density seed; do
  for v in "${values[@]}"; do
    check knityarn numbers 99 "o\.bcc" "echo '{\"$key\": $v}' > y.json ;; \$B/knityarn generate y.json --length 2 -o o.bcc"
  done
done
for v in -1 0 1 10000 10001 4294967297 99999999999999999999 1e3 0x10 010 ' ' '' k; do
  check knitpattern numbers 99 "o\.json" "printf 'Cast on $v sts.\nRow 1 (RS): k$v.\n' > p.instructions.txt ;; \$B/knitpattern convert p.instructions.txt o.json"
  check knitscan numbers 99 "out|out/.*" "\$B/knitscan photo.png --templates knit:240,225,40,$v purl:120,225,40,32 -q -o out"
  check knitrender numbers 99 "o\.exr|o\.png" "\$B/knitrender scene.json -q --threads '$v' -o o.exr"
done
# ---- uninterruptible -------------------------------------------------------------------
signal knitscan interrupt INT 1.5 "\$B/knitscan photo.png --templates \$TPL --scale 2 -q -o out"
signal knitscan interrupt TERM 1.5 "\$B/knitscan photo.png --templates \$TPL --scale 2 -q -o out"
signal knitrender interrupt INT 1.0 "sed 's/\[64, 64\]/[512, 512]/; s/\"spp\": 4/\"spp\": 256/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
signal knitrender interrupt TERM 1.0 "sed 's/\[64, 64\]/[512, 512]/; s/\"spp\": 4/\"spp\": 256/; s/\"albedo\": \[0.9, 0.9, 0.9\],/\"albedo\": [0.9, 0.9, 0.9], \"phase_function\": \"sggx\",/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr --export-mitsuba mts"
signal knitbench interrupt INT 1.0 "\$B/knitbench generate -o d --count 2 --preset ci -q"
# ---- leftovers -------------------------------------------------------------------------
check knitrender leftovers 0 "" "sed 's/\[64, 64\]/[512, 512]/; s/\"spp\": 4/\"spp\": 256/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr & p=\$!; sleep 1.5; kill -9 \$p; wait \$p; exit 0"
check knitrender leftovers 0 "o\.exr|o\.png" "bash -c 'exit 0' & p=\$!; wait \$p; echo x > .o.tmp\$p.exr; echo x > .o.tmp\$p.png; touch -d '2 minutes ago' .o.tmp\$p.* ;; \
  \$B/knitrender scene.json -q -o o.exr && ! ls -A | grep -q tmp"
check knitrender leftovers 2 "" "\$B/knitrender scene.json -q --curves --export-mitsuba mts -o o.exr"
check knitrender leftovers 2 "" "sed 's/fiber_microflake/sggx_diffuse/' scene.json > s.json; sed -i 's/\"albedo\": \[0.9, 0.9, 0.9\],/\"albedo\": [0.9, 0.9, 0.9], \"phase_function\": \"sggx_diffuse\",/' s.json ;; \$B/knitrender s.json -q --export-mitsuba mts -o o.exr"
check knitscan leftovers 2 "" "\$B/knitscan photo.png --templates \$TPL -q -o \$(big \"'d'*300\")"
# ---- wrong codes and unlocated messages ------------------------------------------------
check knitrender codes 2 "" "sed 's/\"fov_deg\": 22.0/\"fov_deg\": 1e400/' scene.json > s.json ;; \$B/knitrender s.json -q -o o.exr"
check knitrender codes 2 "" "\$B/knitrender scene.json -q -o /proc/o.exr"
check knitrender codes 2 "" "ln -s loop loop ;; \$B/knitrender scene.json -q -o loop/o.exr; rc=\$?; rm loop; exit \$rc"
check knitrender codes 2 "" "\$B/knitrender scene.json -q -o \$(big \"'x'*300\").exr"
check knitrender codes 2 "" "\$B/knitrender scene.json -q -o nodir/o.exr"
check knityarn codes 2 "" "\$B/knityarn generate missing.json -o o.bcc"
check knitpattern codes 2 "" "\$B/knitpattern convert pattern.txt o.docx"
check knitscan codes 2 "" "\$B/knitscan photo.png --templates knit:99999999999,1,1,1 -q -o out"
check knitscan codes 2 "" "head -c 3000 photo.png > cut.png ;; \$B/knitscan cut.png --templates \$TPL -q -o out"
check knitscan codes 2 "" "echo 'not an image' > t.png ;; \$B/knitscan t.png --templates \$TPL -q -o out"
check knitscan codes 2 "" "KNIT_MAX_MEMORY=plenty \$B/knitscan photo.png --templates \$TPL -q -o out"
check knitbench codes 2 "" "\$B/knitbench evaluate nowhere -q"

echo
echo "| tool | class | inputs | kept the contract | crashes | hangs | budget refusals |"
echo "|---|---|---:|---:|---:|---:|---:|"
for key in $(printf '%s\n' "${!TRIED[@]}" | sort); do
  IFS='|' read -r tool class <<< "$key"
  echo "| $tool | $class | ${TRIED[$key]} | ${PASS[$key]:-0} | ${CRASH[$key]:-0} | ${HANG[$key]:-0} | ${BUDGET[$key]:-0} |"
done
total=0; for v in "${TRIED[@]}"; do total=$((total + v)); done
echo
echo "$total inputs, $FAILURES broke the contract"
[ "$FAILURES" -eq 0 ]
