#!/usr/bin/env python3
"""The rock of the cutting block against the lab sample's (eq. 59 scaling of R_n, R_s).

The cutting block of the paper's Sec. 8 has discs of radii 1-1.5 mm, 3.4 times the lab
sample's (power law, 0.262-0.653 mm). The lab parameters used unchanged make a weaker rock
(strength scales as R_n / r); `[bonds] strength_reference_radius` scales R_n and R_s by the
ratio of mean radii. This study runs, on 3 seeds each, UCS tests of 100 x 100 mm specimens
and Brazilian tests of 100 mm discs of the block's discs, scaled and unscaled, and the same
tests of the lab-size specimens (10 x 20 mm, 20 mm discs of the lab distribution), and prints
the means with their spread.

    python3 examples/full/cutting_block_strength_study.py [LITHOS] [OUT]

Measured wall time: 26 s on 2 cores (AMD EPYC).
"""
import os, statistics, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import LAB_MEAN_RADIUS, run as run_case, sandstone  # noqa: E402

LITHOS = sys.argv[1] if len(sys.argv) > 1 else "target/release/lithos"
OUT = sys.argv[2] if len(sys.argv) > 2 else "out/cutting_block_strength"



def run(case_text, name):
    return run_case(LITHOS, OUT, case_text, name)


def specimen(name, seed, size, shape, sizes):
    text = f"""job = "specimen"
dimension = 2
seed = {seed}
[specimen]
min = [0.0, 0.0]
max = [{size}, {size if shape == "circle" else (2 * size if name.startswith("lab") else size)}]
{'shape = "circle"' if shape == "circle" else ""}
sizes = {sizes}
target_porosity = 0.13
density = 2600.0
"""
    run(text, f"{name}_specimen_{seed}")
    return os.path.abspath(os.path.join(OUT, f"{name}_specimen_{seed}", "out", "specimen.xyzr"))


def test(job, xyzr, scaling, name):
    text = f'job = "{job}"\ndimension = 2\n[output]\nvtu = false\n' + sandstone(scaling, alpha=0.1)
    text += f'[[particles]]\nkind = "file"\npath = "{xyzr}"\ndensity = 2600.0\n'
    text += "[test]\nstop_fraction = %s\n" % ("0.7" if job == "ucs" else "0.5")
    s = run(text, name)
    return s["peak_stress_pa"] if job == "ucs" else s["tensile_strength_pa"]


lab = '{ distribution = "power_law", min = 2.62e-4, max = 6.53e-4, exponent = -3.5 }'
block = '{ distribution = "uniform", min = 1.0e-3, max = 1.5e-3 }'
scaled = f"strength_reference_radius = {LAB_MEAN_RADIUS}"
rows = {}
for seed in (1, 2, 3):
    lab_box = specimen("lab_box", seed, 0.01, "box", lab)
    lab_disc = specimen("lab_disc", seed, 0.02, "circle", lab)
    blk_box = specimen("block_box", seed, 0.1, "box", block)
    blk_disc = specimen("block_disc", seed, 0.1, "circle", block)
    for key, job, xyzr, sc in [
        ("lab UCS", "ucs", lab_box, ""),
        ("lab sigma_t", "brazilian", lab_disc, ""),
        ("block UCS, R_n scaled", "ucs", blk_box, scaled),
        ("block sigma_t, R_n scaled", "brazilian", blk_disc, scaled),
        ("block UCS, lab R_n", "ucs", blk_box, ""),
    ]:
        rows.setdefault(key, []).append(test(job, xyzr, sc, f"{key.replace(' ', '_').replace(',', '')}_{seed}"))
for key, v in rows.items():
    print(f"{key:28s} mean {statistics.mean(v) / 1e6:7.2f} MPa  sd {statistics.stdev(v) / 1e6:5.2f}  {[round(x / 1e6, 2) for x in v]}")
u = statistics.mean(rows["block UCS, R_n scaled"]) / statistics.mean(rows["lab UCS"]) - 1
t = statistics.mean(rows["block sigma_t, R_n scaled"]) / statistics.mean(rows["lab sigma_t"]) - 1
print(f"block against lab: UCS {100 * u:+.1f} %, sigma_t {100 * t:+.1f} %")
