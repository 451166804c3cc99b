#!/usr/bin/env python3
"""Cutting physics of the pick of examples/cutting_2d.toml: depths of 3 and 5 mean particle
diameters on 3 seeds each, and the similarity check (block, tool and depth scaled by 2 with
R_n, R_s x 2 at the same speed: F_c / w should double).

Each block is 27 depths long (2 to enter, at least 20 of steady window, 5 before the end)
and 3 depths plus 6 mm deep, of the lab sample's disc sizes (the lab parameters apply
unchanged), held at its base and far end; the pick's rake face is 3 depths high, rake and
clearance 10 degrees; alpha = 0 (docs/theory.md, "Cutting measures").

    python3 examples/full/cutting_depth_study.py [LITHOS] [OUT] [--quick | --eight [--seeds=1,2]]
    python3 examples/full/cutting_depth_study.py --anatomy OUT [OUT ...]

--anatomy runs nothing: for every cut already in the OUT folders it prints how the force is
made. Over the steady window: the share of the history's rows in which the pick touches rock
(a cutting force above 1 % of the mean), the mean force while it does, and the share of the
work done in the 10 % largest rows; from bond_breaks.csv: how far ahead of the tip and how
deep below the block's top the bonds break, in depths of cut, and the share broken in tension.
Then, by depth, F_c / sqrt(d) and F_c / d (a brittle, toughness-governed cut has F_c growing
as sqrt(d); a strength-governed one as d) and the exponent of F_c = c d^n between the depths.

Measured wall time: 52 minutes on 2 cores (AMD EPYC; two runs side by side, one thread
each): 3 d about 2 minutes a seed, 5 d 7-17 minutes, the doubled 3 d about 2 minutes;
--eight (8 d, one seed, 2 threads): 23 minutes.
"""
import csv, glob, json, math, os, re, statistics, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import LAB_MEAN_RADIUS, block_specimen, run as run_case, sandstone  # noqa: E402

args = [a for a in sys.argv[1:] if not a.startswith("--")]
LITHOS = args[0] if args else "target/release/lithos"
OUT = args[1] if len(args) > 1 else "out/cutting_depth"
D_MEAN = 2 * LAB_MEAN_RADIUS  # the lab sample's mean diameter (m)
SPEED = 1.134


def run(text, name, threads=2 if "--eight" in sys.argv else 1):
    return run_case(LITHOS, OUT, text, name, threads)


def block(seed, length, height, scale):
    text = block_specimen(seed, length, height, scale)
    run(text, f"block_{seed}_{length:.4f}_{scale}")
    path = os.path.abspath(os.path.join(OUT, f"block_{seed}_{length:.4f}_{scale}", "out", "specimen.xyzr"))
    top = max(float(l.split()[1]) + float(l.split()[3]) for l in open(path) if not l.startswith("#"))
    return path, top


def cut(seed, k, scale=1.0):
    d = k * D_MEAN * scale
    length, height = 27 * d + 2e-3 * scale, 3 * d + 6e-3 * scale
    path, top = block(seed, length, height, scale)
    tip = (-1e-3 * scale, top - d)
    h = 3 * d
    t10 = math.tan(math.radians(10))
    verts = [tip, (tip[0] - h * t10, tip[1] + h), (tip[0] - h * t10 - 4 * d, tip[1] + h), (tip[0] - 4 * d, tip[1] + 4 * d * t10)]
    duration = (length - 4 * d + 1e-3 * scale) / SPEED
    ref = f"strength_reference_radius = {LAB_MEAN_RADIUS}" if scale != 1.0 else ""
    text = f"""dimension = 2
[time]
duration = {duration}
time_step_factor = 0.8
[output]
snapshots = 10
history_rows = 6000
vtu = false
{sandstone(ref)}[[particles]]
kind = "file"
path = "{path}"
density = 2600.0
[[prescribed]]
min = [-1.0, -1.0]
max = [1.0, {1.5e-3 * scale}]
motion = "fixed"
[[prescribed]]
min = [{length - 1.5e-3 * scale}, -1.0]
max = [1.0, 1.0]
motion = "fixed"
[[tools]]
name = "pick"
vertices = {[list(v) for v in verts]}
velocity = [{SPEED}, 0.0]
kn = 5.0e10
friction = 0.4
[cutting]
depth = {d}
rake_angle = 10.0
rock = {{ ucs = 69.0e6, tensile_strength = 17.7e6, friction_angle = 31.4 }}
"""
    return run(text, f"cut_{k}d_seed{seed}_x{scale}")


KEYS = ["mean_cutting_force_n_per_m", "mean_cutting_force_from_work_n_per_m", "mean_cutting_force_ci95_n_per_m",
        "batches", "batches_valid", "mean_normal_force_n_per_m", "cutting_force_std_n_per_m", "peak_cutting_force_n_per_m",
        "evans_peak_force_n_per_m", "nishimatsu_peak_force_n_per_m", "specific_energy_pa", "specific_energy_over_ucs",
        "dominant_frequency_hz", "chip_spacing_m", "steady_travel_m", "particles", "steps", "bonds_broken",
        "energy_balance_error", "_wall"]


def quantile(values, p):
    v = sorted(values)
    return v[int(p * (len(v) - 1))]


def anatomy(outs):
    """How each cut's force is made (see the module's text); prints and returns, by depth in
    diameters, the seeds' mean cutting forces."""
    by_depth = {}
    for folder in outs:
        for d in sorted(glob.glob(os.path.join(folder, "cut_*d_seed*_x1.0"))):
            if not os.path.exists(os.path.join(d, "out", "summary.json")):
                continue  # a run not finished
            k = int(re.search(r"cut_(\d+)d_", d).group(1))
            case = open(os.path.join(d, "case.toml")).read()
            tip = re.search(r"vertices = \[\[([-0-9.e]+), ([-0-9.e]+)\]", case)
            depth = float(re.search(r"^depth = ([0-9.e-]+)", case, re.M).group(1))
            x0, top = float(tip.group(1)), float(tip.group(2)) + depth
            s = json.load(open(os.path.join(d, "out", "summary.json")))
            w0, w1 = s["steady_window_m"]
            rows = [r for r in csv.DictReader(open(os.path.join(d, "out", "history.csv")))
                    if w0 <= float(r["tool_pick_travel"]) <= w1]
            f = [float(r["tool_pick_cutting_force"]) for r in rows]
            mean = statistics.mean(f)
            touching = [x for x in f if x > 0.01 * mean]
            largest = sum(sorted(f)[int(0.9 * len(f)):]) / sum(f)
            breaks = list(csv.DictReader(open(os.path.join(d, "out", "bond_breaks.csv"))))
            ahead = [(float(b["x"]) - x0 - SPEED * float(b["time"])) / depth for b in breaks]
            below = [(top - float(b["y"])) / depth for b in breaks]
            tension = sum(b["mode"] == "tension" for b in breaks) / len(breaks)
            print(f"{os.path.basename(d)}: F_c {s['mean_cutting_force_n_per_m']:.0f} N/m; touching in "
                  f"{len(touching) / len(f):.1%} of {len(f)} rows, {statistics.mean(touching):.0f} N/m while touching, "
                  f"{largest:.0%} of the work in the largest 10 % of rows; {len(breaks)} breaks, ahead of the tip "
                  f"median {quantile(ahead, 0.5):.2f} d (90 %: {quantile(ahead, 0.9):.2f} d), below the top median "
                  f"{quantile(below, 0.5):.2f} d (90 %: {quantile(below, 0.9):.2f} d), {tension:.0%} in tension")
            by_depth.setdefault(k, []).append(s["mean_cutting_force_n_per_m"])
    ks = sorted(by_depth)
    for k in ks:
        m = statistics.mean(by_depth[k])
        print(f"{k} d ({len(by_depth[k])} seeds): F_c {m:.0f} N/m, F_c / sqrt(k) {m / math.sqrt(k):.0f}, F_c / k {m / k:.0f}")
    for a, b in zip(ks, ks[1:]):
        fa, fb = statistics.mean(by_depth[a]), statistics.mean(by_depth[b])
        print(f"exponent n of F_c = c d^n from {a} d to {b} d: {math.log(fb / fa) / math.log(b / a):.2f}")
    if len(ks) > 2:
        fa, fb = statistics.mean(by_depth[ks[0]]), statistics.mean(by_depth[ks[-1]])
        print(f"exponent n from {ks[0]} d to {ks[-1]} d: {math.log(fb / fa) / math.log(ks[-1] / ks[0]):.2f}")
    return by_depth


if "--anatomy" in sys.argv:
    anatomy(sys.argv[sys.argv.index("--anatomy") + 1:])
    sys.exit(0)
results = {}
plan = [(k, s, 1.0) for k in (3, 5) for s in (1, 2, 3)] + [(3, s, 2.0) for s in (1, 2, 3)]
if "--quick" in sys.argv:
    plan = [(3, 1, 1.0)]
if "--eight" in sys.argv:  # the 8 d depth (about 23 minutes a seed on 2 threads)
    seeds = next((a.split("=")[1] for a in sys.argv if a.startswith("--seeds=")), "1")
    plan = [(8, int(x), 1.0) for x in seeds.split(",")]
for k, seed, scale in plan:
    s = cut(seed, k, scale)
    results[f"{k}d seed {seed} x{scale}"] = {key: s.get(key) for key in KEYS}
    print(f"{k}d seed {seed} x{scale}:", json.dumps(results[f"{k}d seed {seed} x{scale}"]), flush=True)
with open(os.path.join(OUT, "results.json"), "w") as f:
    json.dump(results, f, indent=1)
for k, scale in [(3, 1.0), (5, 1.0), (8, 1.0), (3, 2.0)]:
    rows = [v for n, v in results.items() if n.startswith(f"{k}d") and n.endswith(f"x{scale}")]
    if not rows:
        continue
    fc = [r["mean_cutting_force_n_per_m"] for r in rows]
    ci = [r["mean_cutting_force_ci95_n_per_m"] for r in rows]
    m = statistics.mean(fc)
    # the seeds' mean and the interval of that mean from the runs' own intervals
    half = math.sqrt(sum(c * c for c in ci)) / len(ci)
    print(f"{k}d x{scale}: F_c {m:.4g} +- {half:.3g} N/m (seeds {[round(x) for x in fc]}), "
          f"specific energy / UCS {statistics.mean(r['specific_energy_over_ucs'] for r in rows):.4f}, "
          f"peak {statistics.mean(r['peak_cutting_force_n_per_m'] for r in rows):.4g} "
          f"(Nishimatsu {rows[0]['nishimatsu_peak_force_n_per_m']:.4g}, Evans {rows[0]['evans_peak_force_n_per_m']:.4g})")
