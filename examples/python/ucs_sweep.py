#!/usr/bin/env python3
"""UCS strength against the bond strength: a sweep of virtual UCS tests from Python.

Runs examples/ucs_2d.toml with the bonds' normal and tangential strengths R_n = R_t set to
six values, all at once on every core (lithos.sweep), and plots the peak stress against R_n
(ucs_sweep.png) with each test's stress-strain curve. For the paper's brittle bond the
strength grows in proportion to R_n (the dimensionless relation of Sec. 6: UCS r / R_n is a
constant of the packing), so the fitted line passes near the origin.

    pip install ./crates/lithos-py matplotlib
    python3 examples/python/ucs_sweep.py [--out out/ucs_sweep]

About 5 s of runs on 2 cores.
"""

import argparse
import os
import pathlib

import numpy as np

import lithos

HERE = pathlib.Path(__file__).resolve().parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/ucs_sweep", help="output folder")
    ap.add_argument("--workers", type=int, default=None, help="cases at once (all cores)")
    a = ap.parse_args()
    out = pathlib.Path(a.out)

    base = lithos.Case.from_file(HERE.parent / "ucs_2d.toml")
    strengths = np.array([1.5e4, 2.0e4, 2.9e4, 3.5e4, 4.5e4, 6.0e4])  # N/m (per unit thickness)
    cases = [
        base.with_values({"bonds.strength_normal": rn, "bonds.strength_tangential": rn})
        for rn in strengths
    ]
    dirs = [out / f"rn_{rn:.3g}" for rn in strengths]
    summaries = lithos.sweep(cases, dirs, workers=a.workers)

    ucs = np.array([s["peak_stress_pa"] for s in summaries])
    slope, intercept = np.polyfit(strengths, ucs, 1)
    print(f"{'R_n (N/m)':>10} {'UCS (MPa)':>10} {'bonds broken':>13}")
    for rn, s in zip(strengths, summaries):
        print(f"{rn:10.3g} {s['peak_stress_pa'] / 1e6:10.2f} {s['bonds_broken']:13d}")
    print(f"UCS = {slope:.4g} /m x R_n + {intercept / 1e6:.3g} MPa")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed (pip install matplotlib): no picture")
        return
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(strengths / 1e3, ucs / 1e6, "o", label="virtual UCS tests")
    fit = np.linspace(0, strengths.max() * 1.05, 50)
    ax1.plot(fit / 1e3, (slope * fit + intercept) / 1e6, "-", label="least-squares line")
    ax1.set_xlabel("bond strength R_n = R_t (kN/m)")
    ax1.set_ylabel("UCS (MPa)")
    ax1.set_xlim(left=0)
    ax1.set_ylim(bottom=0)
    ax1.legend()
    for rn, d in zip(strengths, dirs):
        c = lithos.read_table(d / "lab_curve.csv")
        ax2.plot(c["strain"] * 1e3, c["stress_pa"] / 1e6, label=f"R_n {rn / 1e3:.3g} kN/m")
    ax2.set_xlabel("axial strain (1e-3)")
    ax2.set_ylabel("axial stress (MPa)")
    ax2.legend(fontsize=8)
    fig.suptitle("lithos: UCS against bond strength (examples/ucs_2d.toml)")
    fig.tight_layout()
    png = out / "ucs_sweep.png"
    fig.savefig(png, dpi=120)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
