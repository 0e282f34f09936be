#!/usr/bin/env python3
"""The wave field along a row of gauges on each side of the body, and the reflection
read from the gauges beyond a given distance from the body.

    scripts/gauge-profile.py RUN_DIR [--harmonic N] [--periods P]

RUN_DIR is a finished run: its case.resolved.toml gives the gauges' x, the first
body's mean x, the period, gravity, depth and analysis window, and its gauges.csv their
records. Each gauge other than one at the body's x is on the left or right side, at its
distance from the body (the rows of cases/validation/reflection-gauge-profile-*.toml, or
a study layout's three gauges). The window is the last P periods (default: the case's
analysis_periods).

Prints, per side:
- each gauge's complex amplitude at N f0 (|Z| and its phase, degrees), a - i b of
  a cos(w t) + b sin(w t) over the window (the integral of the piecewise-linear
  interpolant of the samples, as `analysis::first_harmonic`);
- for each nearest distance d_min: the least squares of Mansard & Funke (1980) over the
  gauges at d >= d_min, Z(x) = I e^{-ikx} + R e^{ikx} (x from the first of them, away
  from the body), at linear theory's k and at the k of least residual within 0.6-1.5
  of it: K_r = |R|/|I| and the residual over sum |Z|^2. A disturbance local to the
  body (the evanescent modes, the wake) shows as a K_r that falls as d_min grows;
- at a harmonic N >= 2, also the fit with a third wave, the forcing wave's bound
  harmonic B e^{-i N k_1 x} (k_1 linear theory's at f0; it travels away from the body
  with the wave at f0), beside the free waves of the fitted k, and the fit of the bound
  wave alone: |I|, |R|, |B| and each residual over sum |Z|^2.
"""
import argparse
import cmath
import csv
import math
import pathlib
import sys
import tomllib


def linear_k(omega, g, depth):
    """omega^2 = g k tanh(k depth), by Newton from the deep-water k."""
    k = omega * omega / g
    for _ in range(100):
        f = g * k * math.tanh(k * depth) - omega * omega
        df = g * math.tanh(k * depth) + g * k * depth / math.cosh(k * depth) ** 2
        step = f / df
        k -= step
        if abs(step) < 1e-15 * k:
            break
    return k


def complex_amplitude(t, y, omega):
    """(2/T) int y e^{-i w t} dt of the piecewise-linear interpolant: a - i b."""
    s = 0j
    for (t0, y0), (t1, y1) in zip(zip(t, y), zip(t[1:], y[1:])):
        dt = t1 - t0
        if dt <= 0.0:
            continue
        # exact integral of the linear segment times e^{-i w t}
        e0, e1 = cmath.exp(-1j * omega * t0), cmath.exp(-1j * omega * t1)
        if abs(omega * dt) < 1e-6:
            s += 0.5 * dt * (y0 * e0 + y1 * e1)
            continue
        slope = (y1 - y0) / dt
        iw = -1j * omega
        s += (y1 * e1 - y0 * e0) / iw - slope * (e1 - e0) / (iw * iw)
    return 2.0 * s / (t[-1] - t[0])


def solve(a, b):
    """x with a x = b (a square, complex), by Gaussian elimination with pivoting."""
    n = len(b)
    m = [row[:] + [bb] for row, bb in zip(a, b)]
    for i in range(n):
        p = max(range(i, n), key=lambda r: abs(m[r][i]))
        m[i], m[p] = m[p], m[i]
        for r in range(i + 1, n):
            f = m[r][i] / m[i][i]
            for c in range(i, n + 1):
                m[r][c] -= f * m[i][c]
    x = [0j] * n
    for i in reversed(range(n)):
        x[i] = (m[i][n] - sum(m[i][c] * x[c] for c in range(i + 1, n))) / m[i][i]
    return x


def fit_waves(x, z, ks):
    """Amplitudes c of sum_w c_w e^{-i k_w x} (a negative k: a wave towards the body)
    of least sum_m |Z_m - ...|^2 (the normal equations), and that residual."""
    cols = [[cmath.exp(-1j * k * xm) for xm in x] for k in ks]
    a = [[sum(u.conjugate() * v for u, v in zip(cu, cv)) for cv in cols] for cu in cols]
    b = [sum(u.conjugate() * zm for u, zm in zip(cu, z)) for cu in cols]
    c = solve(a, b)
    res = sum(
        abs(zm - sum(cw * col[m] for cw, col in zip(c, cols))) ** 2
        for m, zm in enumerate(z)
    )
    return c, res


def least_squares(x, z, k):
    """(I, R, residual) minimising sum |Z_m - I e^{-ikx_m} - R e^{ikx_m}|^2."""
    (i, r), res = fit_waves(x, z, [k, -k])
    return i, r, res


def fitted_k(x, z, k_lin, extra=()):
    """The k within 0.6-1.5 of k_lin whose free waves (with the waves of wavenumbers
    `extra` beside them) leave the least residual."""
    steps = 900
    best = None
    for j in range(steps + 1):
        k = k_lin * (0.6 + 0.9 * j / steps)
        res = fit_waves(x, z, [k, -k, *extra])[1]
        if best is None or res < best[1]:
            best = (k, res)
    return best[0]


def beyond(gauges, first):
    """The gauges from index `first` on: x from the first of them, Z, and sum |Z|^2."""
    use = gauges[first:]
    x = [d - use[0][0] for d, _ in use]
    z = [zz for _, zz in use]
    return use[0][0], x, z, sum(abs(v) ** 2 for v in z)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", type=pathlib.Path)
    ap.add_argument("--harmonic", type=int, default=1)
    ap.add_argument("--periods", type=float)
    args = ap.parse_args()
    with open(args.run_dir / "case.resolved.toml", "rb") as f:
        case = tomllib.load(f)
    period = case["derived"]["period"]
    gravity = abs(case["derived"]["gravity"][1])
    depth = case["tank"]["water_depth"]
    periods = args.periods or case["run"]["analysis_periods"]
    body_x = case["bodies"][0]["center"][0]
    gauge_x = {g["name"]: g["x"] for g in case["gauges"]}
    with open(args.run_dir / "gauges.csv") as f:
        rows = list(csv.reader(f))
    head, data = rows[0], [[float(v) for v in r] for r in rows[1:]]
    t_end = data[-1][0]
    window = [r for r in data if r[0] >= t_end - periods * period - 1e-9 * period]
    t = [r[0] for r in window]
    omega = 2.0 * math.pi * args.harmonic / period
    k_lin = linear_k(omega, gravity, depth)
    k_1 = linear_k(2.0 * math.pi / period, gravity, depth)
    print(
        f"{args.run_dir}: {args.harmonic} f0, window t = {t[0]:.3f}-{t[-1]:.3f} "
        f"({periods:g} periods), linear wavelength {2 * math.pi / k_lin:.2f} D"
    )
    for side in ("left", "right"):
        gauges = []
        sign = -1.0 if side == "left" else 1.0
        for c, name in enumerate(head[1:], start=1):
            d = sign * (gauge_x[name] - body_x)
            if d > 1e-9:
                z = complex_amplitude(t, [r[c] for r in window], omega)
                gauges.append((d, z))
        gauges.sort()
        if len(gauges) < 3:
            sys.exit(f"error: case.resolved.toml: fewer than three gauges on the {side}")
        print(f"\n{side}: distance from the body (D), |Z|, phase (deg)")
        for d, z in gauges:
            print(f"  {d:5.1f}  {abs(z):.5f}  {math.degrees(cmath.phase(z)):7.1f}")
        print("  d_min  gauges  K_r (k_lin)  residual  K_r (k fitted)  k/k_lin  residual")
        for first in range(len(gauges) - 2):
            d_min, x, z, energy = beyond(gauges, first)
            i, r, res = least_squares(x, z, k_lin)
            kf = fitted_k(x, z, k_lin)
            fi, fr, fres = least_squares(x, z, kf)
            print(
                f"  {d_min:5.1f}  {len(z):6d}  {abs(r) / abs(i):11.3f}  {res / energy:8.4f}"
                f"  {abs(fr) / abs(fi):14.3f}  {kf / k_lin:7.3f}  {fres / energy:8.4f}"
            )
        if args.harmonic < 2:
            continue
        k_bound = args.harmonic * k_1
        print(
            f"  with the bound wave at {args.harmonic} k_1 = {k_bound / k_lin:.3f} k_lin:"
            "\n  d_min  gauges  k/k_lin  |I|      |R|      |B|      residual"
            "  bound alone: |B|  residual"
        )
        for first in range(len(gauges) - 3):
            d_min, x, z, energy = beyond(gauges, first)
            kf = fitted_k(x, z, k_lin, [k_bound])
            (i, r, b), res = fit_waves(x, z, [kf, -kf, k_bound])
            (b_alone,), res_alone = fit_waves(x, z, [k_bound])
            print(
                f"  {d_min:5.1f}  {len(z):6d}  {kf / k_lin:7.3f}  {abs(i):.5f}  {abs(r):.5f}"
                f"  {abs(b):.5f}  {res / energy:8.4f}  {abs(b_alone):17.5f}  {res_alone / energy:8.4f}"
            )


if __name__ == "__main__":
    main()
