#!/usr/bin/env python3
"""Speed of the hybrid model against all-particle, for three block depths with the same
particle zone (the top 7 mm of a 40 mm long block, where the pick of examples/cutting_2d.toml
cuts): all-particle blocks 12, 24 and 48 mm deep, against hybrid blocks whose lower part is
Q4 elements, either uniform of 1 mm (1.4 mean particle diameters) or graded (a Gmsh mesh, 1 mm
at the overlap growing to 5 mm; needs gmsh on the PATH), a 2 mm overlap. Same case otherwise,
the same threads, run back to back, median of 3 of each; 1.8 ms of the cut, each model at 0.8
of its own critical step.

    python3 examples/full/cutting_hybrid_speed_study.py [LITHOS] [OUT] [THREADS]

Measured wall time: about 2 minutes on 2 cores (AMD EPYC), one thread a run.
"""
import os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import (  # noqa: E402
    HELD_BASE_AND_END, HELD_END, block_specimen, graded_mesh, lower_elements, run as run_case, sandstone,
    speed_table)

LITHOS = sys.argv[1] if len(sys.argv) > 1 else "target/release/lithos"
OUT = sys.argv[2] if len(sys.argv) > 2 else "out/cutting_hybrid_speed"
THREADS = sys.argv[3] if len(sys.argv) > 3 else "2"
LENGTH, ZONE, OVERLAP, H_EL = 0.04, 0.007, 0.002, 1e-3
H_COARSE, GROWTH = 5e-3, 0.25  # the graded mesh: 1 mm at the overlap, +0.25 mm per mm of depth, to 5 mm
# constrained particles of mass weight below 5 % follow the elements' rotation: lighter ones
# set a coupled step half the particles' own on some meshes (docs/verification.md)
SLAVE = 0.05


def run(text, name):
    return run_case(LITHOS, OUT, text, name, THREADS)


def block(height):
    text = block_specimen(21, LENGTH, height)
    run(text, f"block_{height}")
    path = os.path.abspath(os.path.join(OUT, f"block_{height}", "out", "specimen.xyzr"))
    pts = [list(map(float, l.split())) for l in open(path) if not l.startswith("#") and l.strip()]
    area = sum(3.141592653589793 * p[3] ** 2 for p in pts)
    return path, max(p[1] + p[3] for p in pts), 2600.0 * area / (LENGTH * height)


def case(path, top, rho, height, hybrid):
    tip = (-0.001, top - 2.2e-3)
    verts = [tip, (tip[0] - 1.41e-3, tip[1] + 8e-3), (tip[0] - 12e-3, tip[1] + 8e-3), (tip[0] - 10e-3, tip[1] + 1.8e-3)]
    text = f"""dimension = 2
[time]
duration = 1.8e-3
time_step_factor = 0.8
[output]
snapshots = 0
history_rows = 100
vtu = false
{sandstone()}[[particles]]
kind = "file"
path = "{path}"
density = 2600.0
[[tools]]
name = "pick"
vertices = {[list(v) for v in verts]}
velocity = [1.134, 0.0]
"""
    base = height - ZONE
    if not hybrid:
        return text + HELD_BASE_AND_END
    top_fe = base + OVERLAP
    ny = max(1, round((top_fe - 0.0015) / H_EL))
    nx = round(0.0385 / H_EL)
    mesh = None
    if hybrid == "graded":
        os.makedirs(OUT, exist_ok=True)
        mesh = graded_mesh(os.path.abspath(os.path.join(OUT, f"graded_{height}.msh")), top_fe,
                           H_EL, H_COARSE, GROWTH)
    return text + HELD_END + lower_elements(1.008e10, 0.2417, rho, top_fe, (nx, ny), base,
                                            height + 0.01, mesh=mesh, slave_threshold=SLAVE)


print(f"threads {THREADS}")
# run names (as before: dem, hyb, graded) and each model's `hybrid` argument of case()
speed_table(run, block, case, (0.012, 0.024, 0.048), {"dem": False, "hyb": "uniform", "graded": "graded"})
