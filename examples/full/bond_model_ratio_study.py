#!/usr/bin/env python3
"""The reachable ratio sigma_t / UCS of each bond model on the paper's specimens.

Runs the paper's UCS test (examples/ucs_paper_2d.toml, 50 x 50 mm, 4996 discs) and its
Brazilian test (examples/brazilian_paper_2d.toml, 50 mm disc) with the same packing, contacts
and damping, the bonds swept over each model's strength levers:
- the paper's bond: R_s / R_n (R_n = 2.9e4 N/m);
- the parallel bond: cohesion / tensile strength and the section's radius multiplier lambda,
  its stiffness and tensile strength the paper's bond's spread over the section
  (E_c = k_n / lambda, sigma_c = R_n / (2 lambda r_mean)).
Prints, for every point, UCS, sigma_t, their ratio and E, and each model's reachable range.

    python3 examples/full/bond_model_ratio_study.py [LITHOS] [OUT] [--quick] [--only=MODEL]

- the flat joint: lambda, the unbonded fraction and its gap, the elements, with 4 elements,
  c / sigma_c = 3, tan(phi_b) = 0.7 and mu = 0.8 unless named, its stiffness and tensile
  strength mapped as the parallel bond's.
--quick runs only the ends of each sweep; --only=MODEL (paper, parallel, flat_joint) one model;
--floor, instead, the flat joint's widest and most gapped interfaces (how low the ratio goes). Measured wall time: about 4 minutes on 2 cores
(AMD EPYC), two runs at a time.
"""
import concurrent.futures as cf
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import run as run_case  # noqa: E402

ARGS = [a for a in sys.argv[1:] if not a.startswith("--")]
LITHOS = os.path.abspath(ARGS[0] if ARGS else "target/release/lithos")
OUT = ARGS[1] if len(ARGS) > 1 else "out/bond_model_ratio"
QUICK = "--quick" in sys.argv
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
KN, KT, RN = 1.61129e10, 0.3222e10, 2.9e4


def mean_radius(path):
    rows = [line.split() for line in open(path) if line.strip() and not line.startswith("#")]
    return sum(float(r[3]) for r in rows) / len(rows)


R_MEAN = mean_radius(os.path.join(EXAMPLES, "specimens", "paper_sample_2d.xyzr"))


def case(example, bonds):
    """The example's text with its [bonds] section replaced and its paths made absolute."""
    text = open(os.path.join(EXAMPLES, example)).read()
    start = text.index("[bonds]")
    end = text.index("\n[", start + 1)
    text = text[:start] + "[bonds]\ngap = 0.017\n" + bonds + text[end:]
    text = text.replace('path = "specimens/', f'path = "{os.path.abspath(EXAMPLES)}/specimens/')
    return text.replace("[output]\n", "[output]\nvtu = false\n") if "[output]" in text else \
        text + "\n[output]\nvtu = false\nsnapshots = 0\n"


def paper(rs_rn):
    return f"kn = {KN}\nkt = {KT}\nstrength_normal = {RN}\nstrength_tangential = {RN * rs_rn}\n"


def parallel(c_sigma, lam):
    sigma = RN / (2.0 * lam * R_MEAN)
    return (f'model = "parallel"\ncement_modulus = {KN / lam}\ncement_shear_ratio = {KT / KN}\n'
            f"radius_multiplier = {lam}\ntensile_strength = {sigma}\ncohesion = {sigma * c_sigma}\n")


def flat_joint(lam, c_sigma, elements=4, mu=0.8, phi_b=0.7, unbonded=0.0, gap=0.0):
    sigma = RN / (2.0 * lam * R_MEAN)
    return (f'model = "flat_joint"\ncement_modulus = {KN / lam}\ncement_shear_ratio = {KT / KN}\n'
            f"radius_multiplier = {lam}\nelements = {elements}\ntensile_strength = {sigma}\n"
            f"cohesion = {sigma * c_sigma}\nshear_friction = {phi_b}\njoint_friction = {mu}\n"
            f"unbonded_fraction = {unbonded}\ninstallation_gap = {gap}\n")


def point(model, label, bonds):
    name = f"{model}_{label}".replace("/", "_").replace(",", "_").replace("=", "")
    u = run_case(LITHOS, OUT, case("ucs_paper_2d.toml", bonds), name + "_ucs", threads=1)
    b = run_case(LITHOS, OUT, case("brazilian_paper_2d.toml", bonds), name + "_br", threads=1)
    return model, label, u["peak_stress_pa"], b["tensile_strength_pa"], u["youngs_modulus_pa"], \
        u["poisson_ratio"]


ONLY = [a.split("=", 1)[1] for a in sys.argv[1:] if a.startswith("--only=")]
ratios = [0.25, 4.0] if QUICK else [0.25, 0.5, 1.0, 2.0, 4.0]
points = [("paper", f"Rs/Rn={x}", paper(x)) for x in ratios]
for lam in ([1.0] if QUICK else [0.5, 1.0]):
    points += [("parallel", f"c/sigma_c={x},lambda={lam}", parallel(x, lam)) for x in ratios]
# the flat joint: 4 elements, tan(phi_b) 0.7, mu 0.8 unless named
for lam in ([1.0, 2.0] if QUICK else [1.0, 1.5, 2.0]):
    points += [("flat_joint", f"c/sigma_c=3,lambda={lam}", flat_joint(lam, 3.0))]
if not QUICK:
    points += [
        ("flat_joint", "c/sigma_c=3,lambda=1.5,unbonded=0.3", flat_joint(1.5, 3.0, unbonded=0.3)),
        ("flat_joint", "c/sigma_c=3,lambda=1.5,unbonded=0.3,gap=1e-6",
         flat_joint(1.5, 3.0, unbonded=0.3, gap=1e-6)),
        ("flat_joint", "c/sigma_c=3,lambda=1.5,elements=8", flat_joint(1.5, 3.0, elements=8)),
    ]
if "--floor" in sys.argv:
    # how low the flat joint goes: wider interfaces and more gapped elements
    points = [
        ("flat_joint", "c/sigma_c=3,lambda=2,unbonded=0.3,gap=1e-6",
         flat_joint(2.0, 3.0, unbonded=0.3, gap=1e-6)),
        ("flat_joint", "c/sigma_c=3,lambda=2,unbonded=0.5,gap=2e-6",
         flat_joint(2.0, 3.0, unbonded=0.5, gap=2e-6)),
        ("flat_joint", "c/sigma_c=3,lambda=3", flat_joint(3.0, 3.0)),
        ("flat_joint", "c/sigma_c=3,lambda=3,unbonded=0.5,gap=2e-6",
         flat_joint(3.0, 3.0, unbonded=0.5, gap=2e-6)),
        ("flat_joint", "c/sigma_c=6,lambda=2,mu=1", flat_joint(2.0, 6.0, mu=1.0)),
        ("flat_joint", "c/sigma_c=6,lambda=3,mu=1", flat_joint(3.0, 6.0, mu=1.0)),
    ]
if ONLY:
    points = [p for p in points if p[0] in ONLY]
with cf.ThreadPoolExecutor(2) as pool:
    results = list(pool.map(lambda p: point(*p), points))
print(f"mean radius {R_MEAN:.4e} m\n")
print("| model | levers | UCS (MPa) | sigma_t (MPa) | sigma_t / UCS | E (GPa) | nu |")
print("|---|---|---|---|---|---|---|")
for model, label, ucs, st, e, nu in results:
    print(f"| {model} | {label} | {ucs / 1e6:.1f} | {st / 1e6:.2f} | {st / ucs:.3f} | "
          f"{e / 1e9:.2f} | {nu:.3f} |")
print()
for model in sorted({p[0] for p in points}):
    r = [st / ucs for m, _, ucs, st, _, _ in results if m == model]
    print(f"{model}: sigma_t / UCS from {min(r):.3f} to {max(r):.3f}")
