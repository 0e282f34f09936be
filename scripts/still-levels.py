#!/usr/bin/env python3
"""The mean level of a run's gauges over a window, and how far a second run's lies from it.

    scripts/still-levels.py RUN_A [RUN_B] [--window T0 T1] [--beyond D]

For each gauge of RUN_A at least D diameters (default 0) from the first body's centre
(the gauge above the body counts at 0), its mean elevation over [T0, T1) (default 0 to
2: before the body's waves, which start at t = 0, reach the far gauges). With RUN_B
(a run of the same case in another tank or with another time step) also the mean of
its gauge of the same name, which must stand at the same distance from its body, and
B - A. Then the mean over the gauges of A's levels with its standard error from their
spread (sd / sqrt(n)) and, with RUN_B, the same of B - A and the number of gauges
where B lies lower: where the gauges' levels share a shape along the row, the paired
difference is what tells two runs' still levels apart. Reads each run's
case.resolved.toml and gauges.csv (blank lines skipped).
"""
import csv
import math
import os
import sys
import tomllib


def option(args, key, count):
    if key not in args:
        return None
    i = args.index(key)
    values = [float(v) for v in args[i + 1 : i + 1 + count]]
    if len(values) != count:
        sys.exit(f"{key}: needs {count} number(s)")
    del args[i : i + 1 + count]
    return values


def levels(run, t0, t1):
    """{gauge name: (distance from the first body's centre, mean elevation over [t0, t1))}."""
    with open(os.path.join(run, "case.resolved.toml"), "rb") as f:
        case = tomllib.load(f)
    bodies = case.get("bodies", [])
    if not bodies:
        sys.exit(f"{run}: the case has no body")
    body_x = bodies[0]["center"][0]
    at = {g["name"]: abs(g["x"] - body_x) for g in case["gauges"]}
    with open(os.path.join(run, "gauges.csv"), newline="") as f:
        rows = [r for r in csv.reader(f) if r]
    head = rows[0]
    sel = [[float(v) for v in r] for r in rows[1:] if t0 <= float(r[0]) < t1]
    if not sel:
        sys.exit(f"{run}: no samples in [{t0}, {t1})")
    return {
        name: (at[name], sum(r[j] for r in sel) / len(sel))
        for j, name in enumerate(head)
        if j > 0
    }


def mean_and_se(values):
    m = sum(values) / len(values)
    if len(values) < 2:
        return m, math.nan
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))
    return m, sd / math.sqrt(len(values))


def main(argv):
    args = list(argv)
    t0, t1 = option(args, "--window", 2) or (0.0, 2.0)
    (beyond,) = option(args, "--beyond", 1) or (0.0,)
    if len(args) not in (1, 2):
        sys.exit(__doc__.split("\n\n")[1])
    a = levels(args[0], t0, t1)
    b = levels(args[1], t0, t1) if len(args) == 2 else None
    names = [n for n, (d, _) in a.items() if d >= beyond - 1e-9]
    for n in names:
        if b is not None and (n not in b or abs(b[n][0] - a[n][0]) > 1e-6):
            sys.exit(f"{args[1]}: no gauge {n} at {a[n][0]:.2f} D from the body")
    print(f"mean elevation over t = {t0:g}-{t1:g}, x 10^-3 D")
    print(f"{'gauge':>16} {'distance':>9} {'A':>8}" + ("" if b is None else f" {'B':>8} {'B - A':>8}"))
    for n in names:
        line = f"{n:>16} {a[n][0]:9.2f} {1000 * a[n][1]:+8.1f}"
        if b is not None:
            line += f" {1000 * b[n][1]:+8.1f} {1000 * (b[n][1] - a[n][1]):+8.1f}"
        print(line)
    m, se = mean_and_se([a[n][1] for n in names])
    print(f"A: {len(names)} gauges, level {1000 * m:+.1f} ± {1000 * se:.1f} x 10^-3 D")
    if b is not None:
        diff = [b[n][1] - a[n][1] for n in names]
        m, se = mean_and_se(diff)
        lower = sum(d < 0 for d in diff)
        print(f"B - A: {1000 * m:+.1f} ± {1000 * se:.1f} x 10^-3 D; B lower at {lower} of {len(diff)} gauges")


if __name__ == "__main__":
    main(sys.argv[1:])
