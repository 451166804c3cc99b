"""What the cutting studies share: the paper's calibrated sandstone (examples/ucs_2d.toml)
as case-file text, and running a case the way a user would."""
import json, os, statistics, subprocess, time

LAB_MEAN_RADIUS = 3.5509641284162493e-4  # examples/specimens/ucs_10x20_2d.xyzr, m


def sandstone(bonds_extra="", alpha=0.0):
    """[contact], [bonds] and [damping] of the paper's sandstone; `bonds_extra` is added to
    [bonds] (strength_reference_radius, unbreakable)."""
    return f"""[contact]
kn = 1.61129e10
kt = 0.3222e10
friction = 0.839
[bonds]
gap = 0.05
kn = 1.61129e10
kt = 0.3222e10
strength_normal = 2.9e4
strength_tangential = 2.9e4
{bonds_extra}
[damping]
alpha_t = {alpha}
alpha_r = {alpha}
"""


def run(lithos, out, text, name, threads=None):
    """Writes `text` to OUT/NAME/case.toml, runs it into OUT/NAME/out and returns its summary
    (with `_wall`, the wall time of the command)."""
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    path = os.path.join(d, "case.toml")
    with open(path, "w") as f:
        f.write(text)
    cmd = [lithos] + (["--threads", str(threads)] if threads else [])
    t0 = time.time()
    subprocess.run(cmd + ["run", path, "--out", os.path.join(d, "out"), "--quiet"], check=True,
                   stderr=subprocess.DEVNULL)
    with open(os.path.join(d, "out", "summary.json")) as f:
        s = json.load(f)
    s["_wall"] = time.time() - t0
    return s


# the reduced example's block, and the particles' in-plane constants of examples/ucs_2d.toml
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BLOCK_2D = os.path.join(EXAMPLES, "specimens", "cutting_block_2d.xyzr")
E2, NU2 = 10708335743.161583, 0.31869517433148375


def discs(path):
    """The x y z r rows of a specimen file."""
    return [list(map(float, l.split())) for l in open(path) if not l.startswith("#") and l.strip()]


def bulk_density(pts, area):
    """The discs' 2600 kg/m^3 times their area fraction of `area`."""
    return 2600.0 * sum(3.141592653589793 * p[3] ** 2 for p in pts) / area


def plane_strain(e2, nu2):
    """The plane-strain E, nu whose in-plane moduli are the 2D E2, nu2."""
    return e2 * (1 + 2 * nu2) / (1 + nu2) ** 2, nu2 / (1 + nu2)


def graded_mesh(path, top, fine, coarse, growth, right=0.0385, bottom=0.0015, width=None):
    """Writes a Gmsh 4.1 mesh of Q4 elements on [0, right] x [bottom, top] to `path`: elements
    of size `fine` at the top (the overlap), growing by `growth` per metre of depth to
    `coarse`, with physical curves bottom, right, top, left. With `width` the quadrilaterals
    are extruded along z over [0, width] in layers of `fine` into H8 elements, with physical
    surfaces of the same names (the section recombined full-quad, so that no triangle makes a
    prism). Needs gmsh on the PATH."""
    geo = path[:-4] + ".geo"
    with open(geo, "w") as f:
        f.write(f"""// graded block for the hybrid cut: gmsh {os.path.basename(geo)} -2 -format msh41
Point(1) = {{0, {bottom}, 0}}; Point(2) = {{{right}, {bottom}, 0}};
Point(3) = {{{right}, {top}, 0}}; Point(4) = {{0, {top}, 0}};
Line(1) = {{1, 2}}; Line(2) = {{2, 3}}; Line(3) = {{3, 4}}; Line(4) = {{4, 1}};
Curve Loop(1) = {{1, 2, 3, 4}}; Plane Surface(1) = {{1}};
Field[1] = MathEval; Field[1].F = "min({coarse}, {fine} + {growth}*({top} - y))";
Background Field = 1;
Mesh.MeshSizeExtendFromBoundary = 0; Mesh.MeshSizeFromPoints = 0; Mesh.MeshSizeFromCurvature = 0;
Mesh.Algorithm = 6; Recombine Surface{{1}}; Mesh.RecombinationAlgorithm = {3 if width else 1};
""")
        if width is None:
            f.write("""Physical Curve("bottom") = {1}; Physical Curve("right") = {2};
Physical Curve("top") = {3}; Physical Curve("left") = {4}; Physical Surface("block") = {1};
""")
        else:  # Extrude returns the far face, the volume, then the faces swept by lines 1-4
            f.write(f"""s[] = Extrude {{0, 0, {width}}} {{ Surface{{1}}; Layers{{{max(1, round(width / fine))}}}; Recombine; }};
Physical Surface("bottom") = {{s[2]}}; Physical Surface("right") = {{s[3]}};
Physical Surface("top") = {{s[4]}}; Physical Surface("left") = {{s[5]}}; Physical Volume("block") = {{s[1]}};
""")
    subprocess.run(["gmsh", geo, "-3" if width else "-2", "-format", "msh41", "-o", path], check=True,
                   stdout=subprocess.DEVNULL)
    return path


def lower_elements(e, nu, rho, top, cells, region_bottom, region_top, right=0.0385, bottom=0.0015,
                   mesh=None, slave_threshold=None):
    """[fem] and [coupling] of a hybrid block: Q4 elements from `bottom` to `top` held at their
    bottom and right sides (`cells` of a rectangle, or the Gmsh file `mesh` with those curves),
    the particles above `region_bottom` (`slave_threshold`: [coupling]'s, default 1e-3)."""
    slave = f"slave_threshold = {slave_threshold}\n" if slave_threshold else ""
    grid = (f'{{ kind = "gmsh", path = "{mesh}" }}' if mesh else
            f'{{ kind = "rectangle", element = "Q4", min = [0.0, {bottom}], max = [{right}, {top}], '
            f'cells = [{cells[0]}, {cells[1]}] }}')
    return f"""[fem]
mesh = {grid}
material = {{ youngs_modulus = {e}, poisson_ratio = {nu}, density = {rho}, plane = "strain" }}
constraints = [{{ set = "bottom", components = ["x", "y"] }}, {{ set = "right", components = ["x", "y"] }}]
[coupling]
{slave}particle_region = {{ min = [-0.001, {region_bottom}], max = [0.041, {region_top}] }}
"""

# the block's far end held (its last 1.5 mm), as in examples/cutting_2d.toml
HELD_END = """[[prescribed]]
min = [0.0385, -1.0]
max = [1.0, 1.0]
motion = "fixed"
"""

# the all-particle block held at its base (its lowest 1.5 mm) and its far end
HELD_BASE_AND_END = """[[prescribed]]
min = [-1.0, -1.0]
max = [1.0, 0.0015]
motion = "fixed"
""" + HELD_END


def reduced_cuts():
    """The case texts of the reduced cut all-particle (examples/cutting_2d.toml) and hybrid
    (examples/cutting_hybrid_2d.toml), paired: the same discs and bonds above 5 mm and the
    same tool path; the hybrid's lower part is Q4 elements (1.5 to 7 mm, a 2 mm overlap)."""
    def text(name):
        return open(os.path.join(EXAMPLES, name)).read().replace(
            '"specimens/', '"' + os.path.abspath(EXAMPLES) + "/specimens/")
    return text("cutting_2d.toml"), text("cutting_hybrid_2d.toml")


def in_plane_mises(sxx, syy, sxy):
    """The in-plane von Mises stress (what a disc model and a plane element share)."""
    return (sxx * sxx - sxx * syy + syy * syy + 3 * sxy * sxy) ** 0.5


def block_specimen(seed, length, height, scale=1.0):
    """The case text of a block of the lab sample's disc sizes (radii 0.262-0.653 mm times
    `scale`, power law -3.5), `length` x `height` m, jammed at porosity 0.13."""
    return f"""job = "specimen"
dimension = 2
seed = {seed}
[specimen]
min = [0.0, 0.0]
max = [{length}, {height}]
sizes = {{ distribution = "power_law", min = {2.62e-4 * scale}, max = {6.53e-4 * scale}, exponent = -3.5 }}
target_porosity = 0.13
density = 2600.0
"""


def speed_table(run, block, case, heights, models):
    """The hybrid speed studies' loop: for each block height, every model of `models` (a
    name for each, the first the all-particle one, whose case `case(path, top, rho, height,
    None)` gives) run 3 times back to back; prints the median `loop_time_s` of each and the
    speed-ups over the all-particle one, with particle, element and step counts."""
    names = list(models)
    for height in heights:
        path, top, rho = block(height)
        rows = {}
        for rep in range(3):
            for name in names:
                s = run(case(path, top, rho, height, models[name]), f"h{height}_{name}_{rep}")
                rows.setdefault(name, []).append(s)
        t = {m: statistics.median(r["loop_time_s"] for r in rows[m]) for m in rows}
        base = names[0]
        d = rows[base][0]
        line = f"block {1e3 * height:4.0f} mm: all-particle {d['particles']:5d} particles {t[base]:6.2f} s"
        for m in names[1:]:
            h = rows[m][0]
            line += (f" | {m} {h['particles']:5d} particles {h.get('elements', 0):5d} elements "
                     f"{t[m]:6.2f} s, speed-up {t[base] / t[m]:.2f} ({h['steps']} steps)")
        print(line + f" | {d['steps']} steps, dt {d['time_step_s']:.2e} s", flush=True)
