#!/usr/bin/env python3
"""The reduced cut (examples/cutting_2d.toml) all-particle and hybrid, paired: the same discs
and bonds above 5 mm and the same tool path; the hybrid's lower part is Q4 elements (1.5 to
7 mm, the particles' calibrated constants in the plane-strain reading, a 2 mm overlap,
Lagrange coupling), held at the same base and far end. Prints both models' cut measures.

    python3 examples/full/cutting_hybrid_pair_study.py [LITHOS] [OUT]

Measured wall time: about 2 minutes on 2 cores (AMD EPYC).
"""
import os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import reduced_cuts, run as run_case  # noqa: E402

LITHOS = sys.argv[1] if len(sys.argv) > 1 else "target/release/lithos"
OUT = sys.argv[2] if len(sys.argv) > 2 else "out/cutting_hybrid_pair"
dem, hyb = reduced_cuts()
KEYS = ["mean_cutting_force_n_per_m", "mean_cutting_force_ci95_n_per_m", "batches_valid", "cutting_force_std_n_per_m",
        "dominant_frequency_hz", "frequency_resolution_hz", "chip_spacing_m", "mean_normal_force_n_per_m",
        "specific_energy_pa", "bonds_broken", "particles", "elements", "steps", "energy_balance_error", "wall_time_s"]
for name, text in [("all-particle", dem), ("hybrid", hyb)]:
    s = run_case(LITHOS, OUT, text, name)
    print(name, {k: (round(s[k], 5) if isinstance(s.get(k), float) else s.get(k)) for k in KEYS}, flush=True)
