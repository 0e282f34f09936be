#!/usr/bin/env python3
"""The resolution study: the study quantities of the same cases run at several particle
spacings (one study directory, or its study.csv, per spacing; the spacing is read from
each row's dx column).

    scripts/convergence.py STUDY_A STUDY_B [STUDY_C ...]

For every case that two or more of the studies hold, and each of cd_rms, cl_rms,
cl_mean, eta_rms and the reflection coefficients at f0, it prints the value at each dx
(coarsest first) with its standard error from the period-to-period scatter where
study.csv has one, the change between the two finest spacings relative to the finest
value, and that change over the two values' combined standard error (below 2: the
analysis window cannot tell the two spacings apart). With three spacings or more and a
monotone sequence, it also prints the observed order of convergence p of the three
finest: f = f0 + C dx^p through them (p = ln(|f1 - f2| / |f2 - f3|) / ln r for a
constant refinement ratio r).
"""
import math
import sys

from study_csv import num, rows

QUANTITIES = ["cd_rms", "cl_rms", "cl_mean", "eta_rms", "kr_left_f0", "kr_right_f0"]


def fmt(v):
    return "" if math.isnan(v) else f"{v:.4g}"


def observed_order(dx, f):
    """p of the three finest (dx descending) where f = f0 + C dx^p fits them: the root
    of (f1 - f2) / (f2 - f3) = (h1^p - h2^p) / (h2^p - h3^p) within 0.05 <= p <= 10,
    by bisection (ln |(f1 - f2) / (f2 - f3)| / ln r for a constant ratio r); NaN where
    the sequence is not monotone or no p of that range fits."""
    if len(f) < 3:
        return math.nan
    (h1, h2, h3), (f1, f2, f3) = dx[-3:], f[-3:]
    d12, d23 = f1 - f2, f2 - f3
    if d12 * d23 <= 0 or d23 == 0:
        return math.nan
    target = d12 / d23

    def gap(p):
        return (h1**p - h2**p) / (h2**p - h3**p) - target

    lo, hi = 0.05, 10.0
    if gap(lo) * gap(hi) > 0:
        return math.nan
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if gap(lo) * gap(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    studies = [rows(p) for p in argv[1:]]
    cases = sorted({c for s in studies for c in s})
    print(
        "case | quantity | values (dx: value ± se) | change of the two finest"
        " | over combined se | order p"
    )
    found = False
    for case in cases:
        held = sorted(
            (s[case] for s in studies if case in s), key=lambda r: -num(r, "dx")
        )
        if len(held) < 2:
            continue
        found = True
        dx = [num(r, "dx") for r in held]
        for q in QUANTITIES:
            f = [num(r, q) for r in held]
            if all(math.isnan(v) for v in f):
                continue
            se = [num(r, q + "_se") for r in held]
            values = ", ".join(
                f"{d:g}: {fmt(v)}" + (f" ± {fmt(e)}" if not math.isnan(e) else "")
                for d, v, e in zip(dx, f, se)
            )
            change = (f[-1] - f[-2]) / abs(f[-1]) if f[-1] != 0 else math.nan
            z = abs(f[-1] - f[-2]) / math.hypot(se[-1], se[-2])
            p = observed_order(dx, f)
            print(
                f"{case} | {q} | {values} | {fmt(100 * change)} % | {fmt(z)} | {fmt(p)}"
            )
    if not found:
        sys.exit("no finished case in two of the studies")


if __name__ == "__main__":
    main(sys.argv)
