#!/usr/bin/env python3
"""An independent transcription of ngrc's Rng::normal (random.hpp, ziggurat.hpp)
in plain Python (IEEE doubles, no numpy): splitmix64, xoshiro256**, the
portable exp/log/sqrt, the 128-layer tables and the ziggurat. It prints the
reference values pinned in tests/core/random_test.cpp."""
import struct
import sys

M64 = (1 << 64) - 1


def splitmix64(state):
    state = (state + 0x9E3779B97F4A7C15) & M64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return state, z ^ (z >> 31)


def rotl(x, k):
    return ((x << k) | (x >> (64 - k))) & M64


class Rng:
    def __init__(self, seed):
        st = seed
        self.s = []
        for _ in range(4):
            st, w = splitmix64(st)
            self.s.append(w)

    def next(self):
        s = self.s
        result = (rotl((s[1] * 5) & M64, 7) * 9) & M64
        t = (s[1] << 17) & M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
        return result

    def uniform(self):
        return float(self.next() >> 11) * 2.0**-53


def d2u(x):
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def u2d(b):
    return struct.unpack("<d", struct.pack("<Q", b))[0]


LN2_HI = float.fromhex("0x1.62e42fee00000p-1")
LN2_LO = float.fromhex("0x1.a39ef35793c76p-33")
INV_LN2 = float.fromhex("0x1.71547652b82fep0")
SQRT2 = float.fromhex("0x1.6a09e667f3bcdp0")


def pow2(k):
    return u2d((k + 1023) << 52)


def pexp(x):
    kd = x * INV_LN2
    k = int(kd - 0.5 if kd < 0.0 else kd + 0.5)
    t = (x - k * LN2_HI) - k * LN2_LO
    c = [1.0]
    for n in range(1, 14):
        c.append(c[-1] / n)
    p = c[13]
    for n in range(12, -1, -1):
        p = p * t + c[n]
    return p * pow2(k)


def plog(x):
    bits = d2u(x)
    e = (bits >> 52) - 1023
    m = u2d((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)
    if m > SQRT2:
        m *= 0.5
        e += 1
    f = m - 1.0
    s = f / (2.0 + f)
    w = s * s
    p = 1.0 / 21.0
    for n in range(9, -1, -1):
        p = p * w + 1.0 / (2 * n + 1)
    return e * LN2_HI + (e * LN2_LO + 2.0 * s * p)


def psqrt(x):
    y = u2d((d2u(x) >> 1) + (1023 << 51))
    for _ in range(6):
        y = 0.5 * (y + x / y)
    return y


def density(x):
    return pexp(-0.5 * x * x)


R = 3.442619855899
V = 9.91256303526217e-3
X = [0.0] * 129
X[0] = V / density(R)
X[1] = R
for i in range(1, 127):
    X[i + 1] = psqrt(-2.0 * plog(V / X[i] + density(X[i])))
X[128] = 0.0
F = [density(x) for x in X]
SCALE = [x * 2.0**-53 for x in X]


def with_sign(z, b):
    return u2d(d2u(z) | ((b & 0x80) << 56))


def normal(rng, paths=None):
    while True:
        b = rng.next()
        i = b & 127
        z = float(b >> 11) * SCALE[i]
        if z < X[i + 1]:
            return with_sign(z, b)
        if i == 0:
            if paths is not None:
                paths["tail"] += 1
            while True:
                a = -plog(1.0 - rng.uniform()) / R
                c = -plog(1.0 - rng.uniform())
                if not 2.0 * c < a * a:
                    break
            return with_sign(R + a, b)
        if paths is not None:
            paths["wedge"] += 1
        y = F[i] + rng.uniform() * (F[i + 1] - F[i])
        if y < density(z):
            return with_sign(z, b)


if __name__ == "__main__":
    rng = Rng(1)
    print("seed 1:", ", ".join(normal(rng).hex() for _ in range(12)))
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100000
    rng = Rng(5)
    paths = {"tail": 0, "wedge": 0}
    total = 0.0
    for _ in range(n):
        total += normal(rng, paths)
    print(f"seed 5, sum of {n} in order:", total.hex(), repr(total), paths)
