#!/usr/bin/env python3
"""A purely outgoing wave field made from a run's own records, to measure what the
reflection analysis reads where nothing comes back.

    scripts/outgoing-wave.py RUN_DIR OUT_DIR [--from D] [--decay A] [--k-factor F]

On each side of the body, the record of the gauge D (default 12) diameters from it is
carried out to every farther gauge of that side as a linear wave: each frequency of its
Fourier transform (zero-padded to twice its length, so nothing wraps round) turns by
exp(-i F k(omega) d) over the distance d beyond the source gauge, with k(omega) from the
linear dispersion relation at the tank's depth and gravity, and loses exp(-A d). The
other gauges keep their records. OUT_DIR gets the new gauges.csv and the run's
case.resolved.toml, so that `dfibsph gauges OUT_DIR ...` separates it as it does the run.

The field keeps what the body sends out (its changes from period to period, its
harmonics) and holds no wave travelling towards the body, so the K_r that the
separation reads from it is what those changes, and the decay A, alone make of it.
Pure Python (no numpy); a few seconds for a run of 2000 samples and 80 gauges.
"""
import cmath
import csv
import math
import os
import shutil
import sys
import tomllib


def fft(x, inverse=False):
    """Radix-2 FFT of a list whose length is a power of two."""
    x = list(x)
    n = len(x)
    j = 0
    for i in range(1, n):
        bit = n >> 1
        while j & bit:
            j ^= bit
            bit >>= 1
        j |= bit
        if i < j:
            x[i], x[j] = x[j], x[i]
    size = 2
    while size <= n:
        w = cmath.exp((2j if inverse else -2j) * math.pi / size)
        for start in range(0, n, size):
            wk = 1
            for q in range(size // 2):
                u = x[start + q]
                v = x[start + q + size // 2] * wk
                x[start + q] = u + v
                x[start + q + size // 2] = u - v
                wk *= w
        size <<= 1
    return [v / n for v in x] if inverse else x


def wavenumber(omega, g, depth):
    """Linear dispersion, omega^2 = g k tanh(k h), by bisection to machine precision."""
    if omega == 0.0:
        return 0.0
    lo, hi = 0.0, omega * omega / g + omega / math.sqrt(g * depth)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g * mid * math.tanh(mid * depth) < omega * omega:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def main(argv):
    args = list(argv)
    opts = {"--from": 12.0, "--decay": 0.0, "--k-factor": 1.0}
    for key in opts:
        if key in args:
            i = args.index(key)
            opts[key] = float(args[i + 1])
            del args[i : i + 2]
    if len(args) != 2:
        sys.exit(__doc__.split("\n\n")[1])
    run, out = args
    with open(os.path.join(run, "case.resolved.toml"), "rb") as f:
        case = tomllib.load(f)
    g = -case["derived"]["gravity"][1]
    depth = case["tank"]["water_depth"]
    body_x = case["bodies"][0]["center"][0]
    at = {gauge["name"]: gauge["x"] for gauge in case["gauges"]}
    with open(os.path.join(run, "gauges.csv")) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], [[float(v) for v in r] for r in rows[1:]]
    column = {name: i for i, name in enumerate(head)}
    t = [r[0] for r in data]
    dt, n = t[1] - t[0], len(t)
    size = 1
    while size < 2 * n:
        size *= 2
    omegas = [2 * math.pi * (i if i <= size // 2 else i - size) / (size * dt) for i in range(size)]
    ks = [math.copysign(wavenumber(abs(w), g, depth), w) * opts["--k-factor"] for w in omegas]
    made = {}
    for side in ("left", "right"):
        names = [m for m in at if m.startswith(side) and abs(at[m] - body_x) >= opts["--from"] - 1e-9]
        if not names:
            sys.exit(f"no {side} gauge at or beyond {opts['--from']} D")
        source = min(names, key=lambda m: abs(at[m] - body_x))
        d0 = abs(at[source] - body_x)
        spectrum = fft([r[column[source]] for r in data] + [0.0] * (size - n))
        for m in names:
            d = abs(at[m] - body_x) - d0
            turned = [s * cmath.exp(-1j * k * d - opts["--decay"] * d) for s, k in zip(spectrum, ks)]
            made[m] = [v.real for v in fft(turned, inverse=True)[:n]]
        print(f"{side}: {len(names) - 1} gauges carried from {source} ({d0:g} D)")
    os.makedirs(out, exist_ok=True)
    shutil.copy(os.path.join(run, "case.resolved.toml"), out)
    with open(os.path.join(out, "gauges.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(head)
        for i in range(n):
            w.writerow([repr(made[h][i]) if h in made else rows[i + 1][j] for j, h in enumerate(head)])


if __name__ == "__main__":
    main(sys.argv[1:])
