#!/usr/bin/env python3
"""How much the free surface moves at a run's gauges, window by window.

    scripts/gauge-rms.py RUN_DIR [--window W] [--beyond D] [--until T] [--f0-windows]

For each window of W time units (default 5) from t = 0, the rms elevation of each gauge
about its mean over the window, and the smallest, largest and mean of those over the
gauges: every gauge of a case without a body, or those at least D (default 0) diameters
from the first body's centre. `--until T` stops at T. With `--f0-windows` it also gives,
over two-period windows starting every period, the rms over the gauges of the
amplitude |Z| at the forcing frequency f0 (Z = 2 mean((eta - mean eta) e^{-i omega t})).
Reads RUN_DIR/case.resolved.toml and RUN_DIR/gauges.csv (blank lines skipped).
"""
import cmath
import csv
import math
import os
import sys
import tomllib


def option(args, key, default):
    if key in args:
        i = args.index(key)
        value = float(args[i + 1])
        del args[i : i + 2]
        return value
    return default


def main(argv):
    args = list(argv)
    window = option(args, "--window", 5.0)
    beyond = option(args, "--beyond", 0.0)
    until = option(args, "--until", math.inf)
    f0_windows = "--f0-windows" in args
    if f0_windows:
        args.remove("--f0-windows")
    if len(args) != 1:
        sys.exit(__doc__.split("\n\n")[1])
    run = args[0]
    with open(os.path.join(run, "case.resolved.toml"), "rb") as f:
        case = tomllib.load(f)
    bodies = case.get("bodies", [])
    body_x = bodies[0]["center"][0] if bodies else None
    at = {g["name"]: g["x"] for g in case["gauges"]}
    with open(os.path.join(run, "gauges.csv")) as f:
        rows = [r for r in csv.reader(f) if r]
    head = rows[0]
    data = [[float(v) for v in r] for r in rows[1:] if float(r[0]) <= until]
    columns = [
        j
        for j, name in enumerate(head)
        if j > 0 and (body_x is None or abs(at[name] - body_x) >= beyond - 1e-9)
    ]
    print(f"{run}: {len(columns)} gauges, records to t = {data[-1][0]:.3f}")

    def over(t0, t1, value):
        sel = [r for r in data if t0 <= r[0] < t1]
        return [value([r[j] for r in sel], [r[0] for r in sel]) for j in columns], len(sel)

    def rms(v, _t):
        m = sum(v) / len(v)
        return math.sqrt(sum((x - m) ** 2 for x in v) / len(v))

    t0 = 0.0
    while t0 + window <= data[-1][0] + 1e-9:
        vals, n = over(t0, t0 + window, rms)
        print(
            f"t = {t0:g}-{t0 + window:g}: rms {1000 * min(vals):.1f}-{1000 * max(vals):.1f}"
            f" x 10^-3 D, mean {1000 * sum(vals) / len(vals):.1f} x 10^-3 D ({n} samples)"
        )
        t0 += window
    if f0_windows:
        omega = case["derived"]["omega"]
        period = case["derived"]["period"]

        def amplitude(v, t):
            m = sum(v) / len(v)
            return abs(2 * sum((x - m) * cmath.exp(-1j * omega * s) for x, s in zip(v, t)) / len(v))

        t0 = 0.0
        while t0 + 2 * period <= data[-1][0] + 1e-9:
            vals, _ = over(t0, t0 + 2 * period, amplitude)
            size = math.sqrt(sum(a * a for a in vals) / len(vals))
            print(f"t = {t0:g}-{t0 + 2 * period:g}: |Z| at f0, rms over the gauges {1000 * size:.1f} x 10^-3 D")
            t0 += period


if __name__ == "__main__":
    main(sys.argv[1:])
