#!/usr/bin/env bash
# knitlatent's estimators against the exact Shapley values, and their speed
# (docs/PERFORMANCE.md, "Shapley values"):
#   1. random-weight tanh decoders with n = 12 and 16 latent dimensions (tests/latent/make_decoders.py
#      --bench): exact values, then each sampling method at several error targets, with the
#      error it reaches against the exact values and the decoder evaluations it needed;
#   2. n = 32 and m = 2000 latent vectors (the seed's set-up) to a standard error of 1 % of the
#      largest value.
#   bench/latent-shapley.sh
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh >/dev/null
KL=$PWD/build/tools/knitlatent
WORK=$(mktemp -d /tmp/knitlatent-bench.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
/usr/bin/python3 tests/latent/make_decoders.py "$WORK" --bench
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo)"
# field FILE KEY: a number from knitlatent's JSON (flat keys, or reference.KEY).
field() { tr -d '\n ' <"$1" | grep -o "\"$2\":[^,}]*" | head -n1 | cut -d: -f2; }

echo "n,m,method,error_target,evaluations,seconds,max_error_rel,rms_error_rel,within_2se,same_order"
for n in 12 16; do
  "$KL" shapley "$WORK/mlp$n.onnx" "$WORK/mlp$n.npy" --method exact -o "$WORK/exact$n.json" -q
  m=$(field "$WORK/exact$n.json" m)
  echo "$n,$m,exact,0,$(field "$WORK/exact$n.json" evaluations),$(field "$WORK/exact$n.json" seconds),0,0,1,true"
  for method in permutation stratified; do
    for e in 0.05 0.02 0.01 0.005; do
      "$KL" shapley "$WORK/mlp$n.onnx" "$WORK/mlp$n.npy" --method "$method" --error "$e" \
        --reference "$WORK/exact$n.json" -o "$WORK/r.json" -q
      f=$WORK/r.json
      echo "$n,$m,$method,$e,$(field "$f" evaluations),$(field "$f" seconds),$(field "$f" max_error_relative),$(field "$f" rms_error_relative),$(field "$f" within_2_standard_errors),$(field "$f" same_order)"
    done
  done
done

echo "== n = 32, m = 2000, every standard error at most 1 % of the largest value"
echo "method,evaluations,seconds,wall_s,converged,k_at_95%"
for method in permutation stratified; do
  t0=$(date +%s.%N)
  "$KL" shapley "$WORK/mlp32.onnx" "$WORK/mlp32.npy" --method "$method" --error 0.01 -o "$WORK/n32.json" -q
  t1=$(date +%s.%N)
  f=$WORK/n32.json
  echo "$method,$(field "$f" evaluations),$(field "$f" seconds),$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }'),$(field "$f" converged),$(field "$f" k)"
done
