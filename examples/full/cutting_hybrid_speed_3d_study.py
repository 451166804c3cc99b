#!/usr/bin/env python3
"""Speed of the 3D hybrid model against all-particle, for three block depths with the same
particle zone: the conical pick of examples/cutting_3d.toml cutting 1.5 mm deep into the top
of a block of spheres 20 mm long and 8 mm wide (radii 0.4-0.6 mm, the 3D lab examples' rock).
All-particle blocks are 8, 16 and 32 mm deep, held at their base (the lowest 1 mm) and far end
(the last 1 mm); the hybrid keeps the particles of the top 6 mm and replaces the rest by H8
elements, either uniform of 1 mm (about one sphere diameter) or graded (a Gmsh mesh of the
block's x-y section, 1 mm at the overlap growing to 4 mm, extruded along z in 1 mm layers;
needs gmsh on the PATH), a 2 mm overlap whose top lies 2.5 mm below the cut (its bonds are
unbreakable: a thinner free layer lets the pick plough into it), the elements held at their
base and far end; the
graded mesh also with one-point H8 and hourglass springs (`integration = "reduced"`). The
elements take the spheres' E = 5.8 GPa and nu = 0.28 (docs/verification.md, the 3D UCS test)
and their bulk density. Same case otherwise, the same threads, run back to back, median of 3
of each; 0.8 ms of the cut, each model at 0.8 of its own critical step.

    python3 examples/full/cutting_hybrid_speed_3d_study.py [LITHOS] [OUT] [THREADS] [--zone=0.006]

--zone sets the depth of the spheres' zone (m; the overlap is its lowest 2 mm).

Measured wall time: about 6 minutes on 2 cores (AMD EPYC), one thread a run, the blocks'
packings included.
"""
import os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import graded_mesh, run as run_case, speed_table  # noqa: E402

args = [a for a in sys.argv[1:] if not a.startswith("--")]
LITHOS = args[0] if args else "target/release/lithos"
OUT = args[1] if len(args) > 1 else "out/cutting_hybrid_speed_3d"
THREADS = args[2] if len(args) > 2 else "2"
ZONE = float(next((a.split("=")[1] for a in sys.argv if a.startswith("--zone=")), "0.006"))
LENGTH, WIDTH, OVERLAP = 0.02, 0.008, 0.002
HELD = 1e-3  # the held base and far end (m)
H_EL, H_COARSE, GROWTH = 1e-3, 4e-3, 0.25  # the graded mesh: 1 mm at the overlap, +0.25 mm per mm of depth
E, NU = 5.8e9, 0.28
DURATION = float(os.environ.get("LITHOS_STUDY_DURATION", "0.8e-3"))  # s of the cut
SLAVE = 0.05  # as the 2D study: light constrained rotations follow the elements'


def run(text, name):
    return run_case(LITHOS, OUT, text, name, THREADS)


def block(height):
    text = f"""job = "specimen"
dimension = 3
seed = 23
[specimen]
min = [0.0, 0.0, 0.0]
max = [{LENGTH}, {height}, {WIDTH}]
sizes = {{ distribution = "uniform", min = 4.0e-4, max = 6.0e-4 }}
target_porosity = 0.36
density = 2600.0
"""
    run(text, f"block_{height}")
    path = os.path.abspath(os.path.join(OUT, f"block_{height}", "out", "specimen.xyzr"))
    pts = [list(map(float, l.split())) for l in open(path) if not l.startswith("#") and l.strip()]
    volume = sum(4.0 / 3.0 * 3.141592653589793 * p[3] ** 3 for p in pts)
    return path, max(p[1] + p[3] for p in pts), 2600.0 * volume / (LENGTH * height * WIDTH)


def case(path, top, rho, height, hybrid):
    text = f"""dimension = 3
[time]
duration = {DURATION}
time_step_factor = 0.8
[output]
snapshots = 0
history_rows = 100
vtu = false
[contact]
kn = 1.0e7
kt = 2.0e6
friction = 0.5
[bonds]
gap = 0.05
kn = 1.0e7
kt = 2.0e6
strength_normal = 5.0
strength_tangential = 5.0
[damping]
alpha_t = 0.0
alpha_r = 0.0
[[particles]]
kind = "file"
path = "{path}"
density = 2600.0
[[tools]]
name = "pick"
cone = {{ tip = [-0.0005, {top - 1.5e-3}, {WIDTH / 2}], axis = [-0.7071068, 0.7071068, 0.0], half_angle = 40.0, length = 0.006, segments = 32 }}
velocity = [1.134, 0.0, 0.0]
kn = 5.0e7
friction = 0.4
[[prescribed]]
min = [{LENGTH - HELD}, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
motion = "fixed"
"""
    base = height - ZONE
    if not hybrid:
        return text + f"""[[prescribed]]
min = [-1.0, -1.0, -1.0]
max = [1.0, {HELD}, 1.0]
motion = "fixed"
"""
    top_fe = base + OVERLAP
    right = LENGTH - HELD
    if hybrid in ("graded", "graded_1pt"):
        os.makedirs(OUT, exist_ok=True)
        mesh = graded_mesh(os.path.abspath(os.path.join(OUT, f"graded_{height}.msh")), top_fe, H_EL, H_COARSE,
                           GROWTH, right=right, bottom=HELD, width=WIDTH)
        grid = f'{{ kind = "gmsh", path = "{mesh}" }}'
        sets = ("bottom", "right")
    else:
        cells = [round(right / H_EL), max(1, round((top_fe - HELD) / H_EL)), round(WIDTH / H_EL)]
        grid = (f'{{ kind = "box", element = "H8", min = [0.0, {HELD}, 0.0], max = [{right}, {top_fe}, {WIDTH}], '
                f'cells = {cells} }}')
        sets = ("ymin", "xmax")
    one_point = 'integration = "reduced"\n' if hybrid == "graded_1pt" else ""
    return text + f"""[fem]
{one_point}mesh = {grid}
material = {{ youngs_modulus = {E}, poisson_ratio = {NU}, density = {rho} }}
constraints = [{{ set = "{sets[0]}", components = ["x", "y", "z"] }}, {{ set = "{sets[1]}", components = ["x", "y", "z"] }}]
[coupling]
slave_threshold = {SLAVE}
particle_region = {{ min = [-0.001, {base}, -0.001], max = [{LENGTH + 0.001}, {height + 0.01}, {WIDTH + 0.001}] }}
"""


print(f"threads {THREADS}")
# run names (as before: dem, hyb, graded) and each model's `hybrid` argument of case()
speed_table(run, block, case, (0.008, 0.016, 0.032), {"dem": False, "hyb": "uniform", "graded": "graded", "graded_1pt": "graded_1pt"})
