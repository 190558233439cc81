"""Goldens for dgmn_optim::trig: sin(pi x) and cos(pi x) to 50 digits (mpmath),
rounded to the nearest double.

    /work/venv-ref/bin/python tools/trig_goldens.py > fixtures/optim/trig_goldens.json

The points: uniform draws over the ranges the optimizers and benchmark
functions use (SCA: 2U in [0, 2); F5/F6: 2x for x in [-32, 32]; F8: y in
[-12, 14]), wider ranges up to 1e6, and points next to the quadrant
boundaries (multiples of 1/2, one to a few ulp away).
"""
import json
import math
import random

import mpmath

mpmath.mp.dps = 50
rng = random.Random(20261218)
xs = []
for lo, hi, n in [(-0.25, 0.25, 300), (0.0, 2.0, 600), (-64.0, 64.0, 400),
                  (-12.0, 14.0, 300), (-1e3, 1e3, 200), (-1e6, 1e6, 200)]:
    xs += [rng.uniform(lo, hi) for _ in range(n)]
for k in range(-16, 17):
    b = k / 2.0
    for sign in (1.0, -1.0):
        x = b
        for step in range(1, 8):
            x = math.nextafter(x, sign * math.inf)
            if step in (1, 2, 7):
                xs.append(x)
        xs.append(b + sign * 2.0 ** -32)
xs = sorted(set(xs))
rows = []
for x in xs:
    px = mpmath.pi * mpmath.mpf(x)
    rows.append([repr(x), repr(float(mpmath.sin(px))), repr(float(mpmath.cos(px)))])
print("{")
print('"generator": %s,' % json.dumps("tools/trig_goldens.py (mpmath %s, 50 digits)" % mpmath.__version__))
print('"columns": ["x", "sin(pi x)", "cos(pi x)"],')
print('"rows": [')
print(",\n".join(json.dumps(r) for r in rows))
print("]}")
