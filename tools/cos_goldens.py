"""Goldens for dgmn_optim::trig::cos (radians, |x| <= 2^19 pi/2): cos(x) to
50 digits (mpmath), rounded to the nearest double.

    python tools/cos_goldens.py > fixtures/optim/cos_goldens.json

(any Python with mpmath; this session: mpmath 1.4.1.)

The points: uniform draws over the kernel's range [-pi/4, pi/4], over the
arguments of F7 (Griewank: x_i / sqrt(i), |x_i| <= 600, and twice that for a
shifted optimum), and up to the medium-argument bound 823549.6; the doubles
nearest to k*pi/2 (where the reduction cancels most) for k up to 2^19 and
a few ulp on either side; and small arguments down to 1e-300.
"""
import json
import math
import random

import mpmath

mpmath.mp.dps = 50
rng = random.Random(20261218)
xs = []
for lo, hi, n in [(-math.pi / 4, math.pi / 4, 300), (-1.0, 1.0, 200),
                  (-600.0, 600.0, 500), (-1200.0, 1200.0, 300),
                  (-823549.6, 823549.6, 300)]:
    xs += [rng.uniform(lo, hi) for _ in range(n)]
# F7's arguments x / sqrt(i).
for _ in range(300):
    i = rng.randint(1, 30)
    xs.append(rng.uniform(-600.0, 600.0) / math.sqrt(i))
# Next to multiples of pi/2.
ks = list(range(1, 65)) + [rng.randint(65, 2 ** 19 - 1) for _ in range(120)] + [2 ** 19 - 1]
for k in ks:
    b = float(mpmath.mpf(k) * mpmath.pi / 2)
    for sign in (1.0, -1.0):
        x = b
        xs.append(sign * x)
        for step in range(1, 4):
            x = math.nextafter(x, math.inf)
            xs.append(sign * x)
        x = b
        for step in range(1, 4):
            x = math.nextafter(x, -math.inf)
            xs.append(sign * x)
for e in range(-300, 1, 25):
    xs += [10.0 ** e, -(10.0 ** e) * 3.7]
xs.append(0.0)
xs = sorted(set(x for x in xs if abs(x) <= 823549.6))
rows = [[repr(x), repr(float(mpmath.cos(mpmath.mpf(x))))] for x in xs]
print("{")
print('"generator": %s,' % json.dumps("tools/cos_goldens.py (mpmath %s, 50 digits)" % mpmath.__version__))
print('"columns": ["x", "cos(x)"],')
print('"rows": [')
print(",\n".join(json.dumps(r) for r in rows))
print("]}")
