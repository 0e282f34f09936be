#!/usr/bin/env python3
"""Morison coefficients of Dütsch et al.'s digitised in-line force curve, three ways.

The curve (dutsch1998_kc5_re100_inline_force.csv: t/T, F_x/(rho U^2 D) at 10 phases) is
interpolated by the trigonometric polynomial through its 10 points (harmonics 0-4 and
cos 5 phi). Model: C = F_x/(rho U^2 D/2) = c_d cos|cos| - c_i (pi^2/KC) sin, KC = 5,
body velocity u = -U cos(phi). Printed:
  - first harmonics: c_d = 3 pi a1/8, c_i = -b1 KC/pi^2;
  - least squares in time of the model, on the interpolant;
  - Morison's own method: c_d = (C(0) - C(pi))/2 at the instants of peak velocity,
    c_i = (C(3pi/2) - C(pi/2)) KC/(2 pi^2) at those of peak acceleration.
The same three fits of a run are in its summary.json (morison, morison_least_squares,
morison_at_instants). Results (2.316, 1.432; 2.251, 1.432; 2.060, 1.445) and the curve's
source: cases/validation/REFERENCES.md; docs/validation.md, "How the coefficients are
fitted".
Usage: reference_fits.py [CSV]
"""
import csv
import math
import sys

KC = 5.0


def load(path):
    rows = [r for r in csv.reader(open(path)) if r and not r[0].startswith("#")]
    # one period; the row at t/T = 1 repeats t/T = 0
    return [(float(a), 2.0 * float(b)) for a, b in rows[1:] if float(a) < 1.0]


def basis(t):
    ph = 2.0 * math.pi * t
    b = [1.0]
    for k in range(1, 5):
        b += [math.cos(k * ph), math.sin(k * ph)]
    return b + [math.cos(5 * ph)]


def solve(m, r):
    n = len(r)
    a = [row[:] + [v] for row, v in zip(m, r)]
    for i in range(n):
        p = max(range(i, n), key=lambda k: abs(a[k][i]))
        a[i], a[p] = a[p], a[i]
        for k in range(n):
            if k != i:
                f = a[k][i] / a[i][i]
                for c in range(i, n + 1):
                    a[k][c] -= f * a[i][c]
    return [a[i][n] / a[i][i] for i in range(n)]


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "cases/validation/dutsch1998_kc5_re100_inline_force.csv"
    pts = load(path)
    coef = solve([basis(t) for t, _ in pts], [c for _, c in pts])
    c = lambda t: sum(a * b for a, b in zip(coef, basis(t)))
    n = 4000
    ts = [k / n for k in range(n)]
    a1 = 2.0 / n * sum(c(t) * math.cos(2 * math.pi * t) for t in ts)
    b1 = 2.0 / n * sum(c(t) * math.sin(2 * math.pi * t) for t in ts)
    f1 = [math.cos(2 * math.pi * t) * abs(math.cos(2 * math.pi * t)) for t in ts]
    f2 = [-(math.pi ** 2 / KC) * math.sin(2 * math.pi * t) for t in ts]
    ys = [c(t) for t in ts]
    m = [[sum(x * x for x in f1), sum(x * y for x, y in zip(f1, f2))],
         [sum(x * y for x, y in zip(f1, f2)), sum(y * y for y in f2)]]
    r = [sum(x * y for x, y in zip(f1, ys)), sum(x * y for x, y in zip(f2, ys))]
    lsq = solve(m, r)
    print(f"first harmonics: c_d {3 * math.pi * a1 / 8:.3f}, c_i {-b1 * KC / math.pi ** 2:.3f}")
    print(f"least squares:   c_d {lsq[0]:.3f}, c_i {lsq[1]:.3f}")
    print(f"at the instants: c_d {(c(0.0) - c(0.5)) / 2:.3f}, c_i "
          f"{(c(0.75) - c(0.25)) * KC / (2 * math.pi ** 2):.3f} "
          f"(C(0) {c(0.0):.3f}, C(T/4) {c(0.25):.3f}, C(T/2) {c(0.5):.3f}, C(3T/4) {c(0.75):.3f})")


if __name__ == "__main__":
    main()
