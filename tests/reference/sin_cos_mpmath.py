#!/usr/bin/env python3
"""Reference sines and cosines at 300 bits, from mpmath.

Writes crates/ballbot-core/tests/fixtures/sin_cos_mpmath.json, read by
crates/ballbot-core/tests/trig.rs to bound the error of the core's f64
sine and cosine (`ballbot_core::trig`). The angles are the ones that test
the reduction by pi/2 hardest: the doubles nearest to the multiples of pi/2
up to the kernel's limit 2^20 pi/2 that lie closest to them (the largest
cancellation), their neighbours, the first multiples, the limit itself,
tiny angles, and log-uniform and uniform samples (fixed seed). Each case is
`[x, sin, sin_rest, cos, cos_rest]`: x and the nearest doubles to sin x and
cos x as IEEE bit patterns, and what those lack of the exact values in ulps
of them. With --check, exits 1 if the checked-in file differs.

    .venv/bin/python tests/reference/sin_cos_mpmath.py [--check]
"""

import math
import random
import struct

import mpmath
from mpmath import mp, mpf

from fixture_io import main

mp.prec = 300
#: The core's `trig::KERNEL_LIMIT`, 2^20 pi/2 rounded to a double.
LIMIT = 1048576.0 * (math.pi / 2)
#: Multiples of pi/2 kept for cancellation, the closest to a double.
CLOSEST = 300


def bits(v: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", v))[0]


def with_rest(exact) -> tuple[int, float]:
    """The double nearest `exact` (bits) and `exact` minus it in its ulps."""
    hi = float(exact)
    return bits(hi), float((exact - mpf(hi)) / mpf(math.ulp(hi)))


def angles() -> list[float]:
    half_pi = mp.pi / 2
    # k pi/2 in fixed point (2^-FIXED), and the double nearest to it.
    fixed = 200
    scaled = int(mpmath.floor(half_pi * 2**fixed))
    near = []
    for k in range(1, 2**20 + 1):
        exact = k * scaled
        shift = exact.bit_length() - 53
        m = (exact + (1 << (shift - 1))) >> shift
        near.append((abs(exact - (m << shift)) / exact, math.ldexp(m, shift - fixed)))
    near.sort()
    xs = set()
    for _, x in near[:CLOSEST]:
        xs.update((x, math.nextafter(x, 0), math.nextafter(x, math.inf)))
    for k in range(1, 65):
        x = float(k * half_pi)
        for _ in range(3):
            xs.add(x)
            x = math.nextafter(x, math.inf)
        x = float(k * half_pi)
        for _ in range(2):
            x = math.nextafter(x, 0)
            xs.add(x)
    x = LIMIT
    for _ in range(4):
        xs.add(x)
        x = math.nextafter(x, 0)
    xs.update((5e-324, 1e-300, 2.0**-1022, 2.0**-26, math.nextafter(2.0**-26, 0), 1e-8, 0.5, math.pi / 4,
               math.nextafter(math.pi / 4, math.inf)))
    rng = random.Random(0x5EED)
    for _ in range(600):
        xs.add(2.0 ** rng.uniform(-30, math.log2(LIMIT)))
    for _ in range(400):
        xs.add(rng.uniform(0, 2 * math.pi))
    return sorted(x for x in xs if 0 < x <= LIMIT)


def build():
    cases = []
    for x in angles():
        s_bits, s_rest = with_rest(mpmath.sin(mpf(x)))
        c_bits, c_rest = with_rest(mpmath.cos(mpf(x)))
        cases.append([bits(x), s_bits, s_rest, c_bits, c_rest])
    return {"source": "tests/reference/sin_cos_mpmath.py", "mpmath": mpmath.__version__, "prec": mp.prec,
            "cases": cases}


if __name__ == "__main__":
    raise SystemExit(main(__doc__, "sin_cos_mpmath.json", build))
