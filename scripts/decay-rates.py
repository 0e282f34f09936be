#!/usr/bin/env python3
"""The waves' decay rate along the rows of gauges of several runs, and the rate they
share.

    scripts/decay-rates.py RUN [RUN ...] [--d-min 12]

For each run (a directory `dfibsph gauges` reads) it takes, from each side, the fit
"with a decay in space" over the gauges from d_min on, and prints its decay rate a per D,
the rate's standard error with the gauges' scatter independent, and that error widened
for scatter correlated along the row. Over all the sides given it then prints, with
either error, the inverse-variance weighted mean rate, its standard error, and chi^2 of
the sides about it with its degrees of freedom (sides - 1): a chi^2 near the degrees of
freedom says the sides agree with one rate within their errors. The binary is
$DFIBSPH_BIN, or `dfibsph` on the PATH.
"""
import json
import math
import os
import subprocess
import sys


def nan_for_null(value):
    """A JSON number, NaN for null (a value the fit could not give)."""
    return math.nan if value is None else value


def side_rates(run, d_min):
    """(side, a, se, widened se) of the decaying fit from d_min on, for each side."""
    binary = os.environ.get("DFIBSPH_BIN", "dfibsph")
    try:
        out = subprocess.run([binary, "gauges", run, "--json"], capture_output=True, text=True)
    except OSError as e:
        sys.exit(f"{binary}: cannot run it ({e.strerror}); set DFIBSPH_BIN to the dfibsph binary")
    if out.returncode != 0:
        sys.exit(f"{run}: dfibsph gauges failed: {out.stderr.strip()}")
    rates = []
    for side, fits in json.loads(out.stdout)["sides"].items():
        for fit in fits["decaying"]:
            if abs(fit["d_min"] - d_min) < 0.05:
                se, widened = fit["decay_se"], fit["decay_se_correlated"]
                rates.append((side, fit["decay"], nan_for_null(se), nan_for_null(widened)))
    if not rates:
        sys.exit(f"{run}: no fit with a decay from d_min {d_min} D")
    return rates


def pooled(rates):
    """The weighted mean, its standard error, chi^2 and degrees of freedom."""
    usable = [(a, se) for a, se in rates if math.isfinite(se) and se > 0]
    weights = [1.0 / se**2 for _, se in usable]
    mean = sum(a * w for (a, _), w in zip(usable, weights)) / sum(weights)
    chi2 = sum(((a - mean) / se) ** 2 for a, se in usable)
    return mean, math.sqrt(1.0 / sum(weights)), chi2, len(usable) - 1


def main(argv):
    d_min = 12.0
    if "--d-min" in argv:
        k = argv.index("--d-min")
        try:
            d_min = float(argv[k + 1])
        except (IndexError, ValueError):
            sys.exit("--d-min: wants a distance from the body in D, e.g. --d-min 12")
        argv = argv[:k] + argv[k + 2 :]
    if not argv:
        sys.exit("usage: scripts/decay-rates.py RUN [RUN ...] [--d-min 12]")
    table = [(run, *fit) for run in argv for fit in side_rates(run, d_min)]
    print(f"{'run':60s} {'side':5s} {'a (1/D)':>9s} {'se':>9s} {'se corr.':>9s}")
    for run, side, a, se, widened in table:
        print(f"{run:60s} {side:5s} {a:9.5f} {se:9.5f} {widened:9.5f}")
    if len(table) > 1:
        for name, column in [("independent", 3), ("widened", 4)]:
            mean, se, chi2, dof = pooled([(row[2], row[column]) for row in table])
            print(
                f"weighted mean ({name} errors) {mean:.5f} +- {se:.5f} per D, "
                f"chi^2 {chi2:.1f} for {dof} degrees of freedom"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
