#!/usr/bin/env python3
"""The failure envelope of each bond model: friction angle and cohesion from biaxial tests.

Runs, for the paper's bond, the parallel bond and the flat joint with the parameters of
examples/ucs_2d.toml, examples/ucs_parallel_2d.toml and examples/ucs_flat_joint_2d.toml (the
387-disc 10 x 20 mm specimen),
the UCS test and biaxial tests at confining stresses of 5, 10 and 20 MPa (examples/
biaxial_2d.toml's servo), and fits the Mohr-Coulomb line sigma_1 = sigma_c + k sigma_3 by least
squares over the four peaks: k = (1 + sin phi) / (1 - sin phi), c = sigma_c (1 - sin phi) /
(2 cos phi), and Hoek-Brown's m_i. Prints the peaks, phi, c and m_i; a sandstone's friction
angle is typically 30-40 degrees (over a wide range of confinement) and its m_i 17 +- 4; the
friction angle a Hoek-Brown sandstone of m_i 17 and the same UCS shows over the same four
confinements is printed beside it.

    python3 examples/full/bond_model_envelope_study.py [LITHOS] [OUT] [--case=UCS_CASE]
        [--flat-joint-levers]

--case=UCS_CASE runs one UCS case file instead (a calibration's calibrated_ucs.toml, say),
its paths taken relative to its folder; --flat-joint-levers the flat-joint example with its
friction levers varied (mu of the broken elements, tan(phi_b) of the bonded ones).
Measured wall time: about 2 minutes on 2 cores (AMD EPYC), two runs at a time.
"""
import concurrent.futures as cf
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import run as run_case  # noqa: E402

ARGS = [a for a in sys.argv[1:] if not a.startswith("--")]
LITHOS = os.path.abspath(ARGS[0] if ARGS else "target/release/lithos")
OUT = ARGS[1] if len(ARGS) > 1 else "out/bond_model_envelope"
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
CONFINING = [0.0, 5e6, 10e6, 20e6]


def case(path, sigma3, edits=()):
    """The UCS case at `path` (its particle paths made absolute), as a biaxial test at
    confinement sigma3 when it is positive, with `edits` (old, new) applied."""
    text = open(path).read()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    folder = os.path.dirname(os.path.abspath(path))
    text = re.sub(r'path = "(?!/)', f'path = "{folder}/', text)
    text = re.sub(r"(?m)^snapshots = .*$", "snapshots = 0", text)
    text = re.sub(r"(?m)^vtu = .*\n", "", text).replace("[output]\n", "[output]\nvtu = false\n")
    if sigma3 > 0.0:
        text = text.replace('job = "ucs"', 'job = "biaxial"')
        text = re.sub(r"(?m)^stop_fraction = .*\n", "", text)
        text = text.replace("[test]\n", f"[test]\nconfining_stress = {sigma3}\nstop_fraction = 0.8\n")
    return text


def peak(args):
    model, path, edits, sigma3 = args
    s = run_case(LITHOS, OUT, case(path, sigma3, edits), f"{model}_{int(sigma3 / 1e6)}MPa",
                 threads=1)
    return model, sigma3, s["peak_stress_pa"]


def example(name):
    return os.path.join(EXAMPLES, name)


CASE = [a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--case=")]
if CASE:
    MODELS = [("case", CASE[0], ())]
elif "--flat-joint-levers" in sys.argv:
    MODELS = [(f"flat_joint_mu{mu}_phib{pb}", example("ucs_flat_joint_2d.toml"),
               (("joint_friction = 0.8", f"joint_friction = {mu}"),
                ("shear_friction = 0.7", f"shear_friction = {pb}")))
              for mu, pb in ((0.8, 0.7), (0.3, 0.7), (0.8, 0.2), (0.3, 0.2), (0.3, 0.0))]
else:
    MODELS = [("paper", example("ucs_2d.toml"), ()),
              ("parallel", example("ucs_parallel_2d.toml"), ()),
              ("flat_joint", example("ucs_flat_joint_2d.toml"), ())]
jobs = [(m, path, edits, s3) for m, path, edits in MODELS for s3 in CONFINING]
with cf.ThreadPoolExecutor(2) as pool:
    results = list(pool.map(peak, jobs))
print("| model | sigma_3 (MPa) | peak sigma_1 (MPa) |\n|---|---|---|")
for m, s3, s1 in results:
    print(f"| {m} | {s3 / 1e6:.0f} | {s1 / 1e6:.1f} |")
print()
def mohr_coulomb(pts):
    """The least-squares line sigma_1 = sigma_c + k sigma_3 over `pts`: k, phi, c, sigma_c."""
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    k = sum((p[0] - mx) * (p[1] - my) for p in pts) / sum((p[0] - mx) ** 2 for p in pts)
    sigma_c = my - k * mx
    phi = math.asin((k - 1.0) / (k + 1.0))
    return k, phi, sigma_c * (1.0 - math.sin(phi)) / (2.0 * math.cos(phi)), sigma_c


def hoek_brown_m(pts):
    """Hoek-Brown's m_i of sigma_1 = sigma_3 + sigma_c sqrt(m sigma_3 / sigma_c + 1), sigma_c
    the unconfined peak: least squares of ((sigma_1 - sigma_3) / sigma_c)^2 - 1 = m x,
    x = sigma_3 / sigma_c, over the confined peaks."""
    sc = [p[1] for p in pts if p[0] == 0.0][0]
    xy = [(p[0] / sc, ((p[1] - p[0]) / sc) ** 2 - 1.0) for p in pts if p[0] > 0.0]
    return sum(x * y for x, y in xy) / sum(x * x for x, _ in xy)


for model, _, _ in MODELS:
    pts = [(s3, s1) for m, s3, s1 in results if m == model]
    k, phi, c, sigma_c = mohr_coulomb(pts)
    print(f"{model}: k = {k:.3f}, friction angle {math.degrees(phi):.1f} deg, "
          f"cohesion {c / 1e6:.1f} MPa, intercept {sigma_c / 1e6:.1f} MPa, "
          f"Hoek-Brown m_i {hoek_brown_m(pts):.1f}")
# the reference: a Hoek-Brown sandstone (m_i = 17, Hoek's tables give 17 +- 4) of the same
# unconfined strength read the same way, over the same confinements
for model, _, _ in MODELS:
    sc = [s1 for m, s3, s1 in results if m == model and s3 == 0.0][0]
    ref = [(s3, s3 + sc * math.sqrt(17.0 * s3 / sc + 1.0)) for s3 in CONFINING]
    _, phi, _, _ = mohr_coulomb(ref)
    print(f"{model}: a Hoek-Brown sandstone (m_i 17) of UCS {sc / 1e6:.1f} MPa over the same "
          f"confinements: friction angle {math.degrees(phi):.1f} deg")
