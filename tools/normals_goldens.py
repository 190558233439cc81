"""Goldens for the noise field's normals (dgmn_degrade::normals), written independently of
the Rust code: PCG's 128-bit MCG with the XSL-RR output, seeded as rand_core 0.9's
`seed_from_u64` does (a PCG32 filling the 16 seed bytes), in Python integers, and the
Box-Muller transform of each word in NumPy float64 with the documented bit fields and order
(batches of 64 words: their cosine normals, then their sine normals).

    python tools/normals_goldens.py > fixtures/degrade/normals_goldens.json

Needs numpy. The Rust test (crates/dgmn-degrade/tests/normals.rs) compares the f32 stream
with these values to a few f32 rounding steps.
"""

import json

import numpy as np

M64 = (1 << 64) - 1
M128 = (1 << 128) - 1
MCG_MUL = 0x2360ED051FC65DA44385DF649FCCF645


def seed_state(seed: int) -> int:
    """The Mcg128Xsl64 state of `seed_from_u64(seed)`."""
    state = seed
    out = b""
    for _ in range(4):
        state = (state * 6364136223846793005 + 11634580027462260723) & M64
        xorshifted = (((state >> 18) ^ state) >> 27) & 0xFFFFFFFF
        rot = state >> 59
        x = ((xorshifted >> rot) | (xorshifted << ((32 - rot) & 31))) & 0xFFFFFFFF
        out += x.to_bytes(4, "little")
    return int.from_bytes(out, "little") | 1


def words(seed: int, n: int):
    s = seed_state(seed)
    for _ in range(n):
        s = (s * MCG_MUL) & M128
        rot = s >> 122
        xsl = ((s >> 64) ^ s) & M64
        yield ((xsl >> rot) | (xsl << ((64 - rot) & 63))) & M64


def normals(seed: int, n: int) -> list:
    w = np.array(list(words(seed, (n + 127) // 128 * 64)), dtype=np.uint64)
    hi = (w >> np.uint64(33)).astype(np.float64)
    lo = ((w & np.uint64(0xFFFFFFFF)) >> np.uint64(8)).astype(np.float64)
    # u1 as the f32 the stream computes ((hi + 0.5) rounded to f32, times 2^-31): only the
    # functions are compared, not the documented rounding of the uniform.
    u1 = ((hi.astype(np.float32) + np.float32(0.5)) * np.float32(2.0**-31)).astype(np.float64)
    u2 = lo / 2.0**24
    r = np.sqrt(-2.0 * np.log(u1))
    phi = 2.0 * np.pi * u2
    z1, z2 = r * np.cos(phi), r * np.sin(phi)
    out = []
    for b in range(len(w) // 64):
        out.extend(z1[64 * b : 64 * b + 64])
        out.extend(z2[64 * b : 64 * b + 64])
    return [float(v) for v in out[:n]]


if __name__ == "__main__":
    cases = [{"seed": s, "normals": normals(s, n)} for s, n in [(0, 300), (7, 1000), (2**64 - 1, 300)]]
    print(json.dumps({"generator": "tools/normals_goldens.py (Python integers + NumPy float64)", "cases": cases}))
