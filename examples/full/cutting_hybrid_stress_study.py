#!/usr/bin/env python3
"""Averaged stress in the overlap zone of the hybrid block (the paper's Fig. 24): at 10 points
on the overlap's mid-line (y = 6 mm), the particles' RVE-averaged stress (eq. 51, RVE radius
1 mm, the pairs' forces unweighted) against the elements' stress averaged over the same disc,
at two times. Each point's difference is the largest of |d s_xx|, |d s_yy|, |d s_xy| over the
local in-plane von Mises stress of the elements.

Two loadings of the same hybrid block:
- "punch": the elastic check's 16 mm flat punch (cutting_hybrid_elastic_study.py) pressed
  0.05 d into the block, bonds unbreakable, damping 0.1, held; points x = 12.4 to 27.7 mm
  (under the punch), at 1.7 and 3.0 ms of the hold;
- "cut": the reduced hybrid cut (undamped), points x = 2 to 38 mm, the tip about 14 and 21 mm
  into the block.
Each run writes its equivalent_stress.png (the cut's) beside its outputs.

    python3 examples/full/cutting_hybrid_stress_study.py [LITHOS] [OUT] [--wide]

With --wide only the punch, on a block 24 mm deep (40 mm long, seed 7) with an overlap of 8 mm
(the particles above 8 mm, Q4 elements from 1.5 to 16 mm) so that an RVE of radius 3.5 mm
(about 80 discs) fits in it: points on the overlap's mid-line (y = 12 mm), x = 12.4 to
27.7 mm, at the same two times of the hold. Beside the elements' stress each point then has
the affine (Voigt) stress of the elements' strain, C_V : C^-1 : sigma_FE: the constrained
particles follow the elements' interpolated displacement (eqs. 72-74), which is affine at
their scale, so their bonds feel the Voigt stiffness of the network rather than its relaxed
one. C is the 2D in-plane E2, nu2 of examples/ucs_2d.toml; C_V is isotropic with that
specimen's Voigt modulus (its summary's youngs_modulus_voigt_pa, the same disc sizes and
bonds) and nu_V = (1 - k_t/k_n) / (3 + k_t/k_n), the isotropic network's closed form.

Needs the vtk Python module (pip install vtk). Measured wall time: about 1 minute on 2 cores
(AMD EPYC); about 2 minutes with --wide.
"""
import os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import (  # noqa: E402
    E2, EXAMPLES, HELD_BASE_AND_END, HELD_END, NU2, block_specimen, bulk_density, discs, in_plane_mises,
    lower_elements, reduced_cuts, run as run_case)
import cutting_hybrid_elastic_study as elastic  # noqa: E402
import vtk  # noqa: E402
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

args = [a for a in sys.argv[1:] if not a.startswith("--")]
LITHOS = args[0] if args else "target/release/lithos"
OUT = args[1] if len(args) > 1 else "out/cutting_hybrid_stress"
WIDE = "--wide" in sys.argv
# the overlap's mid-line and the RVE radius: 2 mm overlap (5-7 mm), or 8 mm (8-16 mm) with --wide
Y, RVE = (0.012, 3.5e-3) if WIDE else (0.006, 1.0e-3)


def averaging(points):
    named = ", ".join(f'{{ name = "p{k}", point = [{x}, {Y}] }}' for k, x in enumerate(points))
    return f"""
[averaging]
rve_radius = {RVE}
spacing = 0.05
points = [{named}]
"""


def read(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    pd = r.GetOutput().GetPointData()
    fe = pd.GetArray("fe_stress")
    return vtk_to_numpy(pd.GetArray("averaged_stress")), (vtk_to_numpy(fe) if fe else None)


def difference(a, b, vm):
    """The largest in-plane component difference of two ParaView-ordered tensors over vm."""
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]), abs(a[3] - b[3])) / vm


def affine_stress(fe, voigt):
    """C_V : C^-1 : sigma of the in-plane stress `fe` (ParaView order), C the 2D in-plane
    E2, NU2 and C_V the isotropic `voigt` = (E_V, nu_V)."""
    exx, eyy = (fe[0] - NU2 * fe[1]) / E2, (fe[1] - NU2 * fe[0]) / E2
    gxy = 2 * (1 + NU2) * fe[3] / E2
    ev, nuv = voigt
    f = ev / (1 - nuv * nuv)
    return [f * (exx + nuv * eyy), f * (eyy + nuv * exx), 0.0, ev / (2 * (1 + nuv)) * gxy]


def compare(name, text, points, snapshots, dem_text=None, voigt=None):
    """Runs the hybrid `text` (and the all-particle `dem_text`, the same discs above the
    overlap) with the averaging points; prints the points' stresses and differences (and,
    with `voigt` = (E_V, nu_V), the particles' against the affine stress of the elements'
    strain)."""
    # (examples/cutting_hybrid_2d.toml has these points already)
    def with_points(t):
        return t if "[averaging]" in t else t + averaging(points)
    s = run_case(LITHOS, OUT, with_points(text), name)
    if dem_text:
        run_case(LITHOS, OUT, with_points(dem_text), name + "_dem")
    worst = {}
    for k in snapshots:
        f = f"averaged_stress_{k:06d}.vtu"
        dem, fe = read(os.path.join(OUT, name, "out", "vtk", f))
        ref = read(os.path.join(OUT, name + "_dem", "out", "vtk", f))[0] if dem_text else None
        print(f"{name}, snapshot {k}")
        for j, x in enumerate(points):
            d, e = dem[j], fe[j]  # ParaView's order xx, yy, zz, xy, yz, xz
            vm = in_plane_mises(e[0], e[1], e[3])
            diffs = {"particles-elements": difference(d, e, vm)}
            line = (f"  x = {1e3 * x:4.1f} mm: particles {d[0] / 1e6:7.2f} {d[1] / 1e6:7.2f} {d[3] / 1e6:7.2f}"
                    f" | elements {e[0] / 1e6:7.2f} {e[1] / 1e6:7.2f} {e[3] / 1e6:7.2f}")
            if voigt:
                a = affine_stress(e, voigt)
                diffs["particles-affine"] = difference(d, a, vm)
                line += f" | affine {a[0] / 1e6:7.2f} {a[1] / 1e6:7.2f} {a[3] / 1e6:7.2f}"
            if ref is not None:
                r = ref[j]
                diffs["all-particle-elements"] = difference(r, e, vm)
                diffs["particles-all-particle"] = difference(d, r, vm)
                line += f" | all-particle {r[0] / 1e6:7.2f} {r[1] / 1e6:7.2f} {r[3] / 1e6:7.2f}"
            print(line + f" MPa (xx yy xy) | von Mises {vm / 1e6:6.2f} MPa | " +
                  ", ".join(f"{key} {v:5.1%}" for key, v in diffs.items()))
            for key, v in diffs.items():
                worst[key] = max(worst.get(key, 0.0), v)
        mean = [sum(t[j][c] for j in range(len(points))) / len(points) for t in (dem, fe) for c in (0, 1, 3)]
        print("  mean of the points: particles {:.2f} {:.2f} {:.2f} | elements {:.2f} {:.2f} {:.2f} MPa".format(
            *[m / 1e6 for m in mean]))
    print(f"{name}: largest differences over von Mises " + ", ".join(f"{k} {v:.1%}" for k, v in worst.items())
          + f" (wall time {s['_wall']:.0f} s)", flush=True)


POINTS = [0.01235 + 0.0017 * k for k in range(10)]
if WIDE:
    # the punch on a block 24 mm deep whose overlap is 8 mm: the same pressing and hold
    height = 0.024
    run_case(LITHOS, OUT, block_specimen(7, 0.04, height), "block_wide")
    path = os.path.abspath(os.path.join(OUT, "block_wide", "out", "specimen.xyzr"))
    pts = discs(path)
    text = elastic.case_text(path, elastic.punch_over(pts)).replace("snapshots = 5", "snapshots = 7")
    hyb = text + HELD_END + lower_elements(elastic.E, elastic.NU, bulk_density(pts, 0.04 * height), 0.016,
                                           (55, 21), 0.008, height + 0.01)
    ucs = run_case(LITHOS, OUT, open(os.path.join(EXAMPLES, "ucs_2d.toml")).read().replace(
        '"specimens/', '"' + os.path.abspath(EXAMPLES) + "/specimens/"), "ucs_2d")
    ratio = 0.3222e10 / 1.61129e10  # k_t / k_n of the sandstone
    voigt = (ucs["youngs_modulus_voigt_pa"], (1 - ratio) / (3 + ratio))
    print(f"Voigt bound of the lab specimen's network: E_V {voigt[0] / 1e9:.2f} GPa, nu_V {voigt[1]:.4f} "
          f"(the relaxed E2 {E2 / 1e9:.2f} GPa, nu2 {NU2:.4f})")
    compare("punch_wide", hyb, POINTS, (6, 7), text + HELD_BASE_AND_END, voigt)
    sys.exit(0)
# the punch: 6.2 ms pressing down, 3 ms held; 7 snapshots after t = 0 (6 and 7: the hold's
# 1.7 and 3.0 ms)
punch = elastic.punch_hybrid(elastic.E, elastic.NU).replace("snapshots = 5", "snapshots = 7")
punch_dem = elastic.PUNCH_DEM.replace("snapshots = 5", "snapshots = 7")
compare("punch", punch, POINTS, (6, 7), punch_dem)
dem, cut = reduced_cuts()
dem = dem.replace("duration = 0.026", "duration = 0.0195").replace("snapshots = 40", "snapshots = 3")
cut = cut.replace("duration = 0.026", "duration = 0.0195").replace("snapshots = 40", "snapshots = 3")
compare("cut", cut, [0.002 + 0.004 * k for k in range(10)], (2, 3), dem)
