#!/usr/bin/env python3
"""A finished run's forces and one gauge, period by period and over a window.

    scripts/per-period.py RUN_DIR PERIOD [--gauge NAME] [--window T0 T1]

For each whole period k of length PERIOD from t = 0, over [k PERIOD, (k + 1) PERIOD):
the rms of `cd` and `cl` and the mean of `cl` (RUN_DIR/forces.csv, the first body), and
with --gauge that gauge's elevation (RUN_DIR/gauges.csv): its rms about 0 (the
still-water level, as the study's eta_rms) and its mean. With --window,
over [T0, T1] the gauge's rms about 0 (the still-water level of the case), its mean, and
its rms about that mean. Blank lines are skipped.
"""
import csv
import math
import sys


def column(path, name):
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("t")]
    if rows and name not in rows[0]:
        sys.exit(f"{path}: no column {name}")
    return [float(r["t"]) for r in rows], [float(r[name]) for r in rows]


def within(t, y, t0, t1, open_end=True):
    return [v for s, v in zip(t, y) if t0 <= s and (s < t1 if open_end else s <= t1)]


def rms(v, about=0.0):
    return math.sqrt(sum((x - about) ** 2 for x in v) / len(v))


def main(args):
    gauge = window = None
    if "--gauge" in args:
        i = args.index("--gauge")
        gauge = args[i + 1]
        del args[i : i + 2]
    if "--window" in args:
        i = args.index("--window")
        window = (float(args[i + 1]), float(args[i + 2]))
        del args[i : i + 3]
    if len(args) != 2:
        sys.exit(__doc__.strip().splitlines()[2].strip())
    run, period = args[0], float(args[1])
    t, cd = column(f"{run}/forces.csv", "cd")
    _, cl = column(f"{run}/forces.csv", "cl")
    periods = int(max(t) / period + 1e-9)
    lines = {"cd rms": [], "cl rms": [], "cl mean": []}
    for k in range(periods):
        a, b = k * period, (k + 1) * period
        lines["cd rms"].append(rms(within(t, cd, a, b)))
        c = within(t, cl, a, b)
        lines["cl rms"].append(rms(c))
        lines["cl mean"].append(sum(c) / len(c))
    if gauge:
        tg, eta = column(f"{run}/gauges.csv", gauge)
        each = [within(tg, eta, k * period, (k + 1) * period) for k in range(periods)]
        lines[f"{gauge} rms"] = [rms(v) for v in each]
        lines[f"{gauge} mean"] = [sum(v) / len(v) for v in each]
    for name, values in lines.items():
        print(f"{name:>24}: " + " ".join(f"{v:+.4f}" for v in values))
    if gauge and window:
        v = within(tg, eta, window[0], window[1], open_end=False)
        mean = sum(v) / len(v)
        print(
            f"{gauge} over t = {window[0]:g}-{window[1]:g}: rms about 0 {rms(v):.4f}, "
            f"mean {mean:+.4f}, rms about the mean {rms(v, mean):.4f}"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
