#!/usr/bin/env python3
"""Experiment E4 integrated with scipy's solve_ivp, independently of
railwear's code, and timed against `railwear simulate` end to end.

The model is written here from MODEL.md (sections 3-5; the paper preset:
one vertical and one torsional wheelset mode, one sleeper-supported track
segment, linear contact, cubic creep law, passive track) on the parameters
`railwear params --scenario paper-e4 --format json` prints, and the
irregularity realisation `railwear excitation` exports (Omega_k, A_k,
theta_k: MODEL.md 5.1 asks for exactly that export so that another program
rebuilds the same h(xi)).

What it does, in one run on one machine:

1. a reference: DOP853 at rtol 1e-11 on the output grid (t_k = k dx / v),
   the window max of |w| over 5-7 m;
2. every solve_ivp method (RK45, DOP853, LSODA, Radau, BDF) at tolerances
   1e-6, 1e-7, ... 1e-10 until its window max of |w| is within 1e-6 relative of
   the reference; the time of that solve, with the outputs computed and
   written as CSV (20 of railwear's columns per sample, %.17g), is the
   method's cost; the best method is the cheapest (a solve over --budget
   seconds drops the method: it cannot be the best);
3. `railwear simulate --scenario paper-e4 --out DIR` (CSV at 1 mm, the
   scenario's own settings) as a process, best of several runs; its window
   max of |w| (summary.json) is checked against the reference too;
4. prints the ratio and a Markdown table for docs/benchmarks.md.

Usage (release binary; scipy from scripts/requirements-scipy.txt):

    cargo build --release -p railwear-cli
    .venv-scipy/bin/python scripts/scipy_e4.py --railwear target/release/railwear
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

ACCURACY = 1e-6  # relative, on the window max of |w|


def load(railwear, scenario, workdir):
    """The scenario's parameters and irregularity, from the railwear binary."""
    params = json.loads(
        subprocess.run(
            [railwear, "params", "--scenario", scenario, "--format", "json"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    )
    h_csv = os.path.join(workdir, "h.csv")
    subprocess.run(
        [railwear, "excitation", "--scenario", scenario, "--out", h_csv],
        check=True,
        capture_output=True,
    )
    harmonics = np.loadtxt(h_csv, delimiter=",", skiprows=1)
    return params, harmonics


class Plant:
    """MODEL.md's paper plant: states z_w, dz_w, z_t, dz_t, phi, dphi."""

    def __init__(self, params, harmonics):
        m = params["model"]
        ws = m["wheelset"]
        (vert,) = ws["vertical"]
        (tors,) = ws["torsional"]
        (seg,) = m["track"]["segments"]
        assert m["contact"]["law"] == "linear"
        assert m["creep"]["law"] == "cubic"
        assert seg["support"]["kind"] == "sleepers"
        self.v = m["speed"]
        self.r = ws["radius"]
        self.P = ws["load"]

        def modal(mode):
            mass = mode["mass"]
            om = 2 * np.pi * mode["frequency"]
            return mass, mass * om**2, 2 * mode["damping_ratio"] * mass * om, mode["participation"]

        self.m_w, self.k_s, self.b_s, self.p_w = modal(vert)
        self.J, self.k_phi, self.b_phi, self.p_phi = modal(tors)
        self.m_t = seg["mass"]
        self.k_t0 = seg["stiffness"]
        self.b_t = seg["damping"]
        self.alpha = seg["support"]["variation"]
        self.d = seg["support"]["spacing"]
        self.k_c = m["contact"]["stiffness"]
        self.b_c = m["contact"]["damping"]
        cr = m["creep"]
        self.f11 = cr["f11"]
        self.mu_f = cr["friction"]
        g0 = cr["preload_ratio"]
        u0 = 3 * (1 - (1 - g0) ** (1 / 3))
        self.eps0 = u0 * self.mu_f * self.P / self.f11
        self.Tc0 = -self.mu(self.eps0, self.P) * self.P
        self.z0 = self.P / self.k_t0  # k_ref: the first segment's k_t0
        self.Om, self.A, self.th = harmonics.T

    def mu(self, s, N):
        """Cubic saturation (MODEL.md 4); mu N -> 0 as N -> 0."""
        if N <= 0:
            return np.sign(s) * self.mu_f
        u = self.f11 * abs(s) / (self.mu_f * N)
        g = u - u * u / 3 + u**3 / 27 if u < 3 else 1.0
        return np.sign(s) * self.mu_f * g

    def excitation(self, xi):
        ph = self.Om * xi + self.th
        h = np.dot(self.A, np.sin(ph))
        dh = self.v * np.dot(self.A * self.Om, np.cos(ph))
        dk = self.alpha * self.k_t0 * np.sin(2 * np.pi * xi / self.d)
        return h, dh, dk

    def forces(self, y, h, dh):
        z_w = self.p_w * y[0]
        dz_w = self.p_w * y[1]
        delta = y[2] + h - z_w
        ddelta = y[3] + dh - dz_w
        N = max(0.0, self.P + self.k_c * delta + self.b_c * ddelta)
        eps = -self.r * self.p_phi * y[5] / self.v
        s = self.eps0 + eps
        Tc = -self.mu(s, N) * N
        return N, delta, eps, s, Tc, Tc - self.Tc0

    def rhs(self, t, y):
        xi = self.v * t
        h, dh, dk = self.excitation(xi)
        N, _, _, _, _, T = self.forces(y, h, dh)
        k_t = self.k_t0 + dk
        return [
            y[1],
            (self.p_w * (N - self.P) - self.b_s * y[1] - self.k_s * y[0]) / self.m_w,
            y[3],
            (k_t * self.z0 - N - self.b_t * y[3] - k_t * y[2]) / self.m_t,
            y[5],
            (-self.p_phi * self.r * T - self.b_phi * y[5] - self.k_phi * y[4]) / self.J,
        ]

    def equilibrium(self):
        """At rest at xi = 0 (MODEL.md 9: from rest at the static equilibrium):
        the springs balance the contact force N = P + k_c delta (no rates), and
        the torsion spring the pre-load difference -r T."""
        h, _, dk = self.excitation(0.0)
        k_t = self.k_t0 + dk
        # k_s q = N - P; k_t z_t = k_t z0 - N; N = P + k_c (z_t + h - p q).
        a = np.array(
            [
                [self.k_s + self.p_w**2 * self.k_c, -self.p_w * self.k_c],
                [-self.k_c * self.p_w, k_t + self.k_c],
            ]
        )
        b = np.array([self.p_w * self.k_c * h, k_t * self.z0 - self.P - self.k_c * h])
        q, z_t = np.linalg.solve(a, b)
        y = np.array([q, 0.0, z_t, 0.0, 0.0, 0.0])
        _, _, _, _, _, T = self.forces(y, h, 0.0)
        y[4] = -self.p_phi * self.r * T / self.k_phi
        return y

    def outputs(self, t, Y):
        """20 columns per sample: t, the six states, T, eps, xi, h, dh, dk_t,
        k_t, N, delta, T_c, s, w (= -T eps) and W (= -T_c s)."""
        rows = np.empty((len(t), 20))
        for i, (ti, y) in enumerate(zip(t, Y.T)):
            xi = self.v * ti
            h, dh, dk = self.excitation(xi)
            N, delta, eps, s, Tc, T = self.forces(y, h, dh)
            rows[i, :7] = (ti, *y)
            rows[i, 7:] = (T, eps, xi, h, dh, dk, self.k_t0 + dk, N, delta, Tc, s, -T * eps, -Tc * s)
        return rows


def window_max(plant, t, rows, window):
    xi = plant.v * t
    sel = (xi >= window[0] - 1e-12) & (xi <= window[1] + 1e-12)
    return float(np.max(np.abs(rows[sel, 18]))), int(sel.sum())


class OverBudget(Exception):
    """A solve that took longer than the budget (it cannot be the fastest)."""


def scipy_run(plant, method, rtol, t_eval, window, out_csv, budget=None):
    """One solve_ivp run with its outputs written: (seconds, window max |w|, nfev).
    Raises OverBudget once it has run for `budget` seconds."""
    y0 = plant.equilibrium()
    start = time.perf_counter()
    deadline = start + budget if budget else float("inf")

    def rhs(t, y):
        if time.perf_counter() > deadline:
            raise OverBudget
        return plant.rhs(t, y)

    sol = solve_ivp(
        rhs,
        (0.0, t_eval[-1]),
        y0,
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=rtol * np.array([1e-5, 1e-2, 1e-5, 1e-2, 1e-5, 1e-1]),
    )
    if not sol.success:
        raise RuntimeError(f"{method} rtol {rtol}: {sol.message}")
    rows = plant.outputs(sol.t, sol.y)
    np.savetxt(out_csv, rows, delimiter=",", fmt="%.17g")
    seconds = time.perf_counter() - start
    wmax, _ = window_max(plant, sol.t, rows, window)
    return seconds, wmax, sol.nfev


def railwear_run(railwear, scenario, out):
    start = time.perf_counter()
    subprocess.run(
        [railwear, "simulate", "--scenario", scenario, "--out", out],
        check=True,
        capture_output=True,
    )
    seconds = time.perf_counter() - start
    with open(os.path.join(out, "summary.json")) as f:
        return seconds, json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--railwear", default="target/release/railwear")
    ap.add_argument("--timed", help="the binary to time [default: --railwear]; waited for if it is still being built")
    ap.add_argument("--scenario", default="paper-e4")
    ap.add_argument("--repeats", type=int, default=5, help="railwear runs (best counts)")
    ap.add_argument("--budget", type=float, default=60.0, help="seconds per scipy solve before a method is dropped")
    ap.add_argument("--methods", default="RK45,DOP853,LSODA,Radau,BDF")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as work:
        params, harmonics = load(a.railwear, a.scenario, work)
        plant = Plant(params, harmonics)
        run = params["run"]
        dt = run["output_spacing"] / plant.v
        n = int(round(run["duration"] / dt)) + 1
        t_eval = np.arange(n) * dt
        window = run["window"]
        csv = os.path.join(work, "scipy.csv")

        print(f"scipy {scipy.__version__}, numpy {np.__version__}, {n} samples", file=sys.stderr)
        ref_s, ref, ref_nfev = scipy_run(plant, "DOP853", 1e-11, t_eval, window, csv)
        print(f"reference DOP853 rtol 1e-11: max|w| = {ref!r} ({ref_s:.1f} s, {ref_nfev} f-evals)", file=sys.stderr)

        results = []
        for method in a.methods.split(","):
            for k in range(6, 11):
                rtol = 10.0**-k
                try:
                    s, wmax, nfev = scipy_run(plant, method, rtol, t_eval, window, csv, a.budget)
                except RuntimeError as e:
                    print(f"  {e}", file=sys.stderr)
                    continue
                except OverBudget:
                    print(f"  {method:<6} rtol 1e-{k:<2} dropped: over {a.budget} s", file=sys.stderr)
                    break
                err = abs(wmax - ref) / ref
                print(f"  {method:<6} rtol 1e-{k:<2} {s:8.3f} s  nfev {nfev:7d}  rel. err {err:.2e}", file=sys.stderr)
                if err <= ACCURACY:
                    results.append((s, method, rtol, nfev, err))
                    break

        timed = a.timed or a.railwear
        waited = time.monotonic()
        while not os.path.exists(timed) and time.monotonic() - waited < 1800:
            time.sleep(5)
        times = []
        summary = None
        for i in range(a.repeats):
            s, summary = railwear_run(timed, a.scenario, os.path.join(work, "rw"))
            times.append(s)
        rw = min(times)
        rw_max = summary["abrasion"]["max"]
        rw_err = abs(rw_max - ref) / ref

    results.sort()
    best = results[0] if results else None
    print("| run | settings | end to end [s] | window max abs(w) [N] | rel. error vs reference |")
    print("|---|---|---|---|---|")
    print(f"| scipy reference | DOP853 rtol 1e-11 | {ref_s:.3f} | {ref:.12g} | - |")
    for s, method, rtol, nfev, err in results:
        print(f"| scipy solve_ivp | {method} rtol {rtol:.0e} ({nfev} f-evals) | {s:.3f} | - | {err:.1e} |")
    print(
        f"| railwear simulate | {summary['integrator']} rtol {summary['rtol']:.0e}, CSV 1 mm, best of {a.repeats} "
        f"(median {sorted(times)[len(times) // 2]:.4f} s) | {rw:.4f} | {rw_max:.12g} | {rw_err:.1e} |"
    )
    if best:
        print(f"\nbest scipy method: {best[1]} at rtol {best[2]:.0e}, {best[0]:.3f} s; railwear {rw:.4f} s; ratio {best[0] / rw:.0f}x")
    if rw_err > ACCURACY:
        print(f"railwear's window max differs from the reference by {rw_err:.1e} > {ACCURACY}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
