#!/usr/bin/python3
"""Network outputs (the JSON of `knityarn infer --outputs` or training/yarn/predict.py) against
reference outputs: the same networks, the same number of values, max abs difference <= 1e-4.

  compare_outputs.py REFERENCE.json OUTPUTS.json [OUTPUTS.json ...]   (the outputs are merged)
"""
import json
import sys

want, got = json.load(open(sys.argv[1])), {}
for f in sys.argv[2:]:
    got.update(json.load(open(f)))
assert set(got) == set(want), (sorted(got), sorted(want))
assert all(len(got[k]) == len(want[k]) for k in got), {k: (len(got[k]), len(want[k])) for k in got}
worst = max(abs(a - b) for k in got for a, b in zip(got[k], want[k]))
print(f"max abs difference over {len(got)} networks: {worst:.2e}")
assert worst <= 1e-4, worst
