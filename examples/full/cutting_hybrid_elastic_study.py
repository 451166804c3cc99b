#!/usr/bin/env python3
"""The hybrid model's elastic check: the pick of examples/cutting_2d.toml pressed 0.05 d into
the block (bonds unbreakable) and held, all-particle against hybrid (particles above 5 mm,
Q4 elements from 1.5 to 7 mm, a 2 mm overlap with Lagrange coupling; both held at the same
base and far end). The elements take the
particles' calibrated constants in the plane-strain reading of the 2D in-plane E2, nu2
(E = E2 (1 + 2 nu2) / (1 + nu2)^2, nu = nu2 / (1 + nu2)); the wrong reading (E2, nu2 as
plane-strain constants) is run beside it.

    python3 examples/full/cutting_hybrid_elastic_study.py [LITHOS] [OUT]

Measured wall time: about 35 s on 2 cores (AMD EPYC).
"""
import os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import (  # noqa: E402
    BLOCK_2D as XYZR, HELD_BASE_AND_END, HELD_END, E2, NU2, bulk_density, discs, lower_elements, plane_strain, run as run_case, sandstone)

LITHOS = sys.argv[1] if len(sys.argv) > 1 else "target/release/lithos"
OUT = sys.argv[2] if len(sys.argv) > 2 else "out/cutting_hybrid_elastic"
D = 2.2e-3
pts = discs(XYZR)
RHO = bulk_density(pts, 0.04 * 0.012)
X0 = 0.02
top = max(p[1] + p[3] for p in pts if abs(p[0] - X0) < 2e-3)

# the pick above the surface at x = 20 mm, lowered 0.05 d below the first touch and held
tip = (X0, top + 0.2e-3)
verts = [tip, (tip[0] - 1.16e-3, tip[1] + 6.6e-3), (tip[0] - 10e-3, tip[1] + 6.6e-3), (tip[0] - 8.8e-3, tip[1] + 1.8e-3)]
SPEED, T_DOWN = 0.05, (0.2e-3 + 0.05 * D) / 0.05

def case_text(xyzr, vertices):
    """The case lowering the tool of `vertices` 0.2 mm + 0.05 d at SPEED and holding it 3 ms
    on the block of `xyzr` (bonds unbreakable, damping 0.1), without supports."""
    return f"""dimension = 2
[time]
duration = {T_DOWN + 3e-3}
time_step_factor = 0.8
[output]
snapshots = 5
history_rows = 500
{sandstone("unbreakable = true", alpha=0.1)}[[particles]]
kind = "file"
path = "{xyzr}"
density = 2600.0
[[tools]]
name = "pick"
vertices = {[list(v) for v in vertices]}
velocity = [0.0, "-{SPEED} * (1 - signum(t - {T_DOWN})) / 2"]
kn = 5.0e10
friction = 0.4
"""


BASE = case_text(XYZR, verts)
DEM = BASE + HELD_BASE_AND_END


def hybrid(e, nu):
    return BASE + HELD_END + lower_elements(e, nu, RHO, 0.007, (55, 8), 0.005, 0.02)


def run(text, name):
    return run_case(LITHOS, OUT, text, name)


E, NU = plane_strain(E2, NU2)

def compare(tag, dem, hyb):
    res = {"all-DEM": run(dem, f"{tag}dem"), "hybrid": run(hyb(E, NU), f"{tag}hybrid"),
           "hybrid, wrong reading": run(hyb(E2, NU2), f"{tag}hybrid_wrong")}
    f0 = res["all-DEM"]["tools"][0]["normal_force_n"]
    for k, s in res.items():
        fn = s["tools"][0]["normal_force_n"]
        print(f"{tag or 'pick '}{k:24s} normal force {fn:10.2f} N/m  ({100 * (fn / f0 - 1):+.2f} %)  "
              f"particles {s['particles']}  elements {s.get('elements', 0)}  wall {s['wall_time_s']:.1f} s")


# a flat punch 16 mm wide, pressed 0.05 d below its first touch: the load spread over many
# discs, so that the substrate's compliance shows
def punch_over(points):
    """The 16 mm flat punch 0.2 mm above the highest disc under it."""
    top16 = max(p[1] + p[3] for p in points if abs(p[0] - X0) < 8e-3)
    return [(X0 - 8e-3, top16 + 0.2e-3), (X0 + 8e-3, top16 + 0.2e-3), (X0 + 8e-3, top16 + 5e-3),
            (X0 - 8e-3, top16 + 5e-3)]


punch = punch_over(pts)
old = f"vertices = {[list(v) for v in verts]}"
new = f"vertices = {[list(v) for v in punch]}"
PUNCH_DEM = DEM.replace(old, new)


def punch_hybrid(e, nu):
    return hybrid(e, nu).replace(old, new)


if __name__ == "__main__":
    compare("", DEM, hybrid)
    compare("punch ", PUNCH_DEM, punch_hybrid)
