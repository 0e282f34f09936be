#!/usr/bin/env python3
"""Mean fluid velocity of a fully periodic cell, from a run's forces.csv.

In a cell periodic in x and y (no walls, no free surface), the only force on the fluid
is the body's reaction, so the fluid's mean velocity obeys M_f du/dt = -F_x exactly
(F = F_ib + M_in a_s, the force on the body; M_f = rho (L_x L_y - V)). This script
integrates that balance and prints, over the last N periods, the first harmonics of
the mean fluid velocity against the body's velocity u_s = -U cos(phi), and the ratio
of their in-phase parts to phi/(1 - phi), phi = V/(L_x L_y) (docs/validation.md,
"Cell size"). It also prints the Morison coefficients of the in-line force in the frame
that moves with the mean fluid: F - rho V dubar/dt (the mean fluid's acceleration acts
as a uniform pressure gradient on the body) against u_s - ubar. That second fit is a
model of the cell effect, not an exact result. Units as the run's (D = U = rho = 1,
single body of diameter 1).

Usage: cell_drift.py RUN_DIR CELL_LENGTH CELL_HEIGHT PERIOD PERIODS_ANALYSED
"""
import csv
import math
import sys


def main():
    run, lx, ly, period, n = sys.argv[1], *map(float, sys.argv[2:6])
    area, v = lx * ly, math.pi / 4.0
    m_f = area - v
    records = list(csv.DictReader(open(f"{run}/forces.csv")))
    body = records[0]["body"]  # a single body: the cell's only force on the fluid
    rows = [(float(r["t"]), float(r["fx"]), float(r["u"])) for r in records if r["body"] == body]
    ubar, hist = 0.0, []
    for (t0, f0, _), (t1, f1, us) in zip(rows, rows[1:]):
        ubar -= 0.5 * (f0 + f1) * (t1 - t0) / m_f
        # the force in the frame of the mean fluid velocity: F - rho V dubar/dt
        hist.append((t1, ubar, us, f1 + v * f1 / m_f, us - ubar, f1))
    t_end = hist[-1][0]
    win = [h for h in hist if h[0] >= t_end - n * period - 1e-9]
    omega = 2.0 * math.pi / period

    def harmonic(k):
        a = sum(h[k] * math.cos(omega * h[0]) for h in win) * 2.0 / len(win)
        b = sum(h[k] * math.sin(omega * h[0]) for h in win) * 2.0 / len(win)
        return a, b

    (ua, ub), (sa, _) = harmonic(1), harmonic(2)
    phi = v / area
    # Morison fits (first harmonics) of F against u_s, and of F - rho V dubar/dt against
    # the relative velocity u_r = u_s - ubar = -U_r cos(omega t - eps)
    ra, rb = harmonic(4)
    u_r, eps = math.hypot(ra, rb), math.atan2(-rb, -ra)

    def morison(k, u_amp, rot):
        fa, fb = harmonic(k)
        a = fa * math.cos(rot) + fb * math.sin(rot)
        b = -fa * math.sin(rot) + fb * math.cos(rot)
        # C = F / (rho U^2 D / 2): c_d = 3 pi a_C / 8, c_i = -b_C KC / pi^2, KC = period
        return (3.0 * math.pi * 2.0 * a / (8.0 * u_amp ** 2),
                -2.0 * b * period / (math.pi ** 2 * u_amp))

    plain, rel = morison(5, 1.0, 0.0), morison(3, u_r, eps)
    print(f"Morison (first harmonics, window of this script): c_d {plain[0]:.4f}, c_i {plain[1]:.4f}; "
          f"in the mean fluid's frame (U_r = {u_r:.4f}, phase {math.degrees(eps):+.2f} deg): "
          f"c_d {rel[0]:.4f}, c_i {rel[1]:.4f}")
    print(f"cell {lx:g} x {ly:g}: phi = {phi:.5f}; mean fluid velocity: cos part {ua:+.5f}, "
          f"sin part {ub:+.5f} (body: cos part {sa:+.5f}); in-phase ratio / (phi/(1-phi)) = "
          f"{ua / sa / (phi / (1.0 - phi)):.4f}")


if __name__ == "__main__":
    main()
