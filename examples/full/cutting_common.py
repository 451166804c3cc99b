"""What the cutting studies share: the paper's calibrated sandstone (examples/ucs_2d.toml)
as case-file text, and running a case the way a user would."""
import json, os, subprocess, time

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
