#!/usr/bin/env python3
"""Compare two finished runs of the same case (for example the same case on two
backends): the in-line force coefficient over the analysed periods, and the Morison
fits and force statistics of summary.json.

    scripts/compare-runs.py RUN_A RUN_B

Prints the rms difference of C_d(t) (B interpolated at A's sample times) over A's
analysis window as a percentage of A's peak |C_d| there, and for every fit in
summary.json the relative difference of c_d and c_i, and of cd_rms, cl_rms and cl_mean.
"""
import csv
import json
import sys
from bisect import bisect_left


def forces(run):
    with open(f"{run}/forces.csv") as f:
        rows = list(csv.DictReader(f))
    return [float(r["t"]) for r in rows], [float(r["cd"]) for r in rows]


def interpolate(t, ts, ys):
    k = min(max(bisect_left(ts, t), 1), len(ts) - 1)
    t0, t1 = ts[k - 1], ts[k]
    w = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
    return ys[k - 1] * (1 - w) + ys[k] * w


def main(a, b):
    sa, sb = (json.load(open(f"{r}/summary.json")) for r in (a, b))
    t0, t1 = sa["analysis_window"]
    ta, ca = forces(a)
    tb, cb = forces(b)
    pairs = [(c, interpolate(t, tb, cb)) for t, c in zip(ta, ca) if t0 <= t <= t1]
    peak = max(abs(c) for c, _ in pairs)
    rms = (sum((x - y) ** 2 for x, y in pairs) / len(pairs)) ** 0.5
    print(f"C_d(t) over t = {t0:.3f}..{t1:.3f}: rms difference {rms:.4g} = "
          f"{100 * rms / peak:.3f} % of the peak |C_d| {peak:.4g} ({len(pairs)} samples)")
    ba, bb = sa["bodies"][0], sb["bodies"][0]
    for fit in ("morison", "morison_least_squares", "morison_at_instants"):
        if fit in ba and fit in bb:
            for k in ("c_d", "c_i"):
                x, y = ba[fit][k], bb[fit][k]
                print(f"{fit} {k}: {x:.4f} vs {y:.4f} ({100 * (y - x) / x:+.3f} %)")
    for k in ("cd_rms", "cl_rms", "cl_mean"):
        x, y = ba[k], bb[k]
        rel = f"({100 * (y - x) / abs(x):+.3f} %)" if x != 0 else ""
        print(f"{k}: {x:.5g} vs {y:.5g} {rel}")
    for ga, gb in zip(sa.get("gauges", []), sb.get("gauges", [])):
        x, y = ga["eta_rms"], gb["eta_rms"]
        print(f"gauge {ga['name']} eta_rms: {x:.5g} vs {y:.5g} ({100 * (y - x) / x:+.3f} %)")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
