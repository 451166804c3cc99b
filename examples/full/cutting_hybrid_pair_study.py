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
from cutting_common import run as run_case  # noqa: E402

LITHOS = sys.argv[1] if len(sys.argv) > 1 else "target/release/lithos"
OUT = sys.argv[2] if len(sys.argv) > 2 else "out/cutting_hybrid_pair"
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
XYZR = os.path.join(ROOT, "specimens", "cutting_block_2d.xyzr")
E2, NU2 = 10708335743.161583, 0.31869517433148375  # examples/ucs_2d.toml, in-plane
pts = [list(map(float, l.split())) for l in open(XYZR) if not l.startswith("#") and l.strip()]
RHO = 2600.0 * sum(3.141592653589793 * p[3] ** 2 for p in pts) / (0.04 * 0.012)

dem = open(os.path.join(ROOT, "cutting_2d.toml")).read().replace("specimens/", ROOT + "/specimens/")
hyb = dem.replace("""[[prescribed]]
min = [-1.0, -1.0]
max = [1.0, 0.0015]
motion = "fixed"
""", "") + f"""
[fem]
mesh = {{ kind = "rectangle", element = "Q4", min = [0.0, 0.0015], max = [0.0385, 0.007], cells = [55, 8] }}
material = {{ youngs_modulus = {E2 * (1 + 2 * NU2) / (1 + NU2) ** 2}, poisson_ratio = {NU2 / (1 + NU2)}, density = {RHO}, plane = "strain" }}
constraints = [{{ set = "bottom", components = ["x", "y"] }}, {{ set = "right", components = ["x", "y"] }}]

[coupling]
particle_region = {{ min = [-0.001, 0.005], max = [0.041, 0.02] }}
"""
KEYS = ["mean_cutting_force_n_per_m", "mean_cutting_force_ci95_n_per_m", "batches_valid", "cutting_force_std_n_per_m",
        "dominant_frequency_hz", "frequency_resolution_hz", "chip_spacing_m", "mean_normal_force_n_per_m",
        "specific_energy_pa", "bonds_broken", "particles", "elements", "steps", "energy_balance_error", "wall_time_s"]
for name, text in [("all-particle", dem), ("hybrid", hyb)]:
    s = run_case(LITHOS, OUT, text, name)
    print(name, {k: (round(s[k], 5) if isinstance(s.get(k), float) else s.get(k)) for k in KEYS}, flush=True)
