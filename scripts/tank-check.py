#!/usr/bin/env python3
"""The tank check: the study quantities of the same cases in two tanks (two study
directories, or their study.csv files), for example a tank against one twice as long.

    scripts/tank-check.py STUDY_A STUDY_B [--tolerance 0.05]

A and B may also be run directories (`dfibsph run`'s, or a study's runs/NAME), each
holding its summary.json; two single runs are compared whatever their case names. Either
may be a comma-separated list of repeated runs of the same cases (in the same tank,
differing only by, say, the time step): each quantity is then their mean, with the
standard error of the mean sqrt(sum se_i^2) / n, and the runs' own spread (largest less
smallest) is printed beside it.

For every case both hold and each of cd_rms, cl_rms, cl_mean and eta_rms it prints A, B,
the difference B - A relative to |B| (B is the reference), the combined standard error
sqrt(se_A^2 + se_B^2) of the two values from their period-to-period scatter (the
`*_se` columns of study.csv), and the difference over it. A quantity passes where the
relative difference is within the tolerance; where it is not, but the difference is
within two combined standard errors, it is marked "within scatter": the analysis window
cannot tell the tanks apart there. cl_mean is also given relative to B's cl_rms, since a
mean near zero makes a relative difference meaningless.
"""
import math
import sys

from study_csv import num, rows

QUANTITIES = ["cd_rms", "cl_rms", "cl_mean", "eta_rms"]


def under_one_name(tables):
    """Single-run tables of one case (a run each) under the first table's case name, so
    that runs named differently compare as one case."""
    name = next(iter(tables[0]))
    return [{name: next(iter(t.values()))} for t in tables]


def repeated_rows(spec):
    """The rows of one study or run, or the mean rows of comma-separated repeated runs
    (the cases all of them hold), with the runs' spread per quantity."""
    runs = [rows(p) for p in spec.split(",")]
    if len(runs) == 1:
        return runs[0]
    if all(len(r) == 1 for r in runs):
        runs = under_one_name(runs)
    common = [c for c in runs[0] if all(c in r for r in runs)]
    mean = {}
    for case in common:
        row = {"case": case}
        for q in QUANTITIES:
            values = [num(r[case], q) for r in runs]
            errors = [num(r[case], q + "_se") for r in runs]
            row[q] = sum(values) / len(values)
            row[q + "_se"] = math.sqrt(sum(e * e for e in errors)) / len(errors)
            row[q + "_spread"] = max(values) - min(values)
        mean[case] = row
    return mean


def spread_note(row, q):
    """The repeated runs' spread of a quantity, where the row is a mean of several."""
    spread = row.get(q + "_spread")
    return "" if spread is None else f" [runs' spread {spread:.3g}]"


def main(argv):
    tol = 0.05
    if "--tolerance" in argv:
        k = argv.index("--tolerance")
        tol = float(argv[k + 1])
        del argv[k : k + 2]
    if len(argv) != 3:
        sys.exit(__doc__)
    a, b = repeated_rows(argv[1]), repeated_rows(argv[2])
    common = [c for c in a if c in b]
    if not common and len(a) == 1 and len(b) == 1:
        # two single runs of one case in two tanks: compare them under A's name
        a, b = under_one_name([a, b])
        common = list(a)
    if not common:
        sys.exit("no finished case in both studies")
    print(f"A = {argv[1]}, B = {argv[2]} (reference), tolerance {100 * tol:g} %")
    print("case | quantity | A | B | (B - A)/|B| | combined se | |B - A|/se | verdict")
    for case in common:
        ra, rb = a[case], b[case]
        for q in QUANTITIES:
            va, vb = num(ra, q), num(rb, q)
            se = math.hypot(num(ra, q + "_se"), num(rb, q + "_se"))
            rel = (vb - va) / abs(vb) if vb != 0 else math.nan
            z = abs(vb - va) / se if se > 0 else math.nan
            if abs(rel) <= tol:
                verdict = "within tolerance"
            elif z <= 2:
                verdict = "within scatter"
            else:
                verdict = "differs"
            extra = ""
            if q == "cl_mean":
                extra = f" (difference {abs(vb - va) / num(rb, 'cl_rms'):.1%} of B's cl_rms)"
            print(
                f"{case} | {q} | {va:.4g}{spread_note(ra, q)} | {vb:.4g}{spread_note(rb, q)} | "
                f"{rel:+.1%} | {se:.2g} | {z:.1f} | {verdict}{extra}"
            )


if __name__ == "__main__":
    main(sys.argv)
