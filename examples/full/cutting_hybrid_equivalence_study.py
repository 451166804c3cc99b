#!/usr/bin/env python3
"""All-particle against hybrid, paired by seed, 3 seeds: the reduced cut of
examples/cutting_2d.toml and examples/cutting_hybrid_2d.toml on blocks 52 mm long (12 mm
deep, the same disc sizes), so that the steady window (from 2 depths into the block to 5
before its end) is about 37 mm of travel, about 40 chip cycles at the reduced cut's 1.3 kHz.
Each pair has the same discs and bonds above 5 mm and the same tool path (the tip 2.2 mm
below the block's top). Prints each model's cut measures, the paired differences of the mean
cutting force with their 90 % interval (Student t, 2 degrees of freedom) against +-15 % of
the all-particle mean (an equivalence test), the standard deviations' ratio and the dominant
frequencies, and draws both models' cutting force on one picture per seed (the paper's Fig.
25, OUT/cutting_forces_seed*.png, by `lithos compare-cuts`).

    python3 examples/full/cutting_hybrid_equivalence_study.py [LITHOS] [OUT] [--deep] [--seeds=1-12] [--reuse]

With --deep the blocks are 24 mm deep and the hybrid's particle zone 14 mm (elements from 1.5
to 12 mm, the overlap 10-12 mm), and the hybrid slaves the rotations of particles whose mass
weight is below 5 % (`slave_threshold = 0.05`: with the default a light rotation can halve the
coupled step). --seeds=A-B runs the seeds A to B (default 1-3); the interval's t quantile has
the seeds' count less one degrees of freedom. --reuse reads the runs already in OUT (their
summary.json) instead of running them again, to add seeds to an earlier study made with the
same binary.

Measured wall time: 5.6 minutes on 2 cores (AMD EPYC; two runs side by side, one thread each),
14 minutes with --deep, about 4.5 minutes a seed with --deep (--seeds=1-24: 49 minutes for
the first 12, 72 for the next 12 beside other work; --seeds=25-32 and --seeds=33-40 took 14
minutes each on a later release, about 1.7 minutes a seed).
"""
import concurrent.futures, csv, json, math, os, re, statistics, subprocess, sys, time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cutting_common import block_specimen, bulk_density, discs, reduced_cuts, run as run_case  # noqa: E402

args = [a for a in sys.argv[1:] if not a.startswith("--")]
LITHOS = args[0] if args else "target/release/lithos"
OUT = args[1] if len(args) > 1 else "out/cutting_hybrid_equivalence"
LENGTH, HEIGHT, DEPTH, SPEED = 0.052, 0.012, 2.2e-3, 1.134
# --deep: a block 24 mm deep whose particle zone is 14 mm (the overlap 10-12 mm), deeper than
# the all-particle cut's cracks reach (8 mm under the tip on the 12 mm block)
DEEP = "--deep" in sys.argv
if DEEP:
    HEIGHT = 0.024
_span = next((a.split("=")[1] for a in sys.argv if a.startswith("--seeds=")), "1-3").split("-")
SEEDS = tuple(range(int(_span[0]), int(_span[-1]) + 1))
# Student t, 0.95 quantile, by degrees of freedom (a two-sided 90 % interval)
T95 = {1: 6.313752, 2: 2.919986, 3: 2.353363, 4: 2.131847, 5: 2.015048, 6: 1.943180, 7: 1.894579,
       8: 1.859548, 9: 1.833113, 10: 1.812461, 11: 1.795885, 12: 1.782288, 13: 1.770933, 14: 1.761310,
       15: 1.753050, 16: 1.745884, 17: 1.739607, 18: 1.734064, 19: 1.729133, 20: 1.724718,
       21: 1.720743, 22: 1.717144, 23: 1.713872, 24: 1.710882, 25: 1.708141, 26: 1.705618,
       27: 1.703288, 28: 1.701131, 29: 1.699127, 30: 1.697261, 31: 1.695519}
assert 2 <= len(SEEDS) <= 32, "between 2 and 32 seeds"
T90 = T95[len(SEEDS) - 1]


# --reuse: a run whose summary.json is already in OUT is read, not run again (to add seeds
# to an earlier study with the same binary)
REUSE = "--reuse" in sys.argv


def run_or_reuse(lithos, out, text, name, threads=None):
    path = os.path.join(out, name, "out", "summary.json")
    if REUSE and os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    return run_case(lithos, out, text, name, threads)


def block(seed):
    text = block_specimen(seed, LENGTH, HEIGHT)
    run_or_reuse(LITHOS, OUT, text, f"block_{seed}_{HEIGHT}")
    return os.path.abspath(os.path.join(OUT, f"block_{seed}_{HEIGHT}", "out", "specimen.xyzr"))


def cases(path):
    """The pair's case texts on the block at `path`."""
    pts = discs(path)
    top = max(p[1] + p[3] for p in pts)
    tip = top - DEPTH
    verts = [[-0.001, tip], [-0.00241, tip + 8e-3], [-0.013, tip + 8e-3], [-0.011, tip + 1.8e-3]]
    rho = bulk_density(pts, LENGTH * HEIGHT)
    end = LENGTH - 1.5e-3
    dem, hyb = reduced_cuts()
    out = []
    for text in (dem, hyb):
        text = re.sub(r'path = "[^"]*cutting_block_2d.xyzr"', f'path = "{path}"', text)
        text = re.sub(r"vertices = \[\[.*\]\]", f"vertices = {verts}", text)
        text = text.replace("duration = 0.026 ", f"duration = {(LENGTH - 10.5e-3) / SPEED:.6f} ")
        text = text.replace("min = [0.0385, -1.0]", f"min = [{end}, -1.0]")
        text = text.replace("max = [0.0385, 0.007], cells = [55, 8]",
                            f"max = [{end}, 0.007], cells = [{round(55 * end / 0.0385)}, 8]")
        text = text.replace("max = [0.041, 0.02]", f"max = [{LENGTH + 1e-3}, {HEIGHT + 0.01}]")
        if DEEP:
            text = text.replace("0.007], cells = [", "0.012], cells = [").replace(
                ", 8] }", ", 15] }").replace("min = [-0.001, 0.005]", "min = [-0.001, 0.010]")
            if "[coupling]" in text:
                text = text.replace("[coupling]\n", "[coupling]\nslave_threshold = 0.05\n")
                assert "slave_threshold = 0.05" in text
        text = re.sub(r"density = 2156\.[0-9]*,", f"density = {rho},", text)
        text = text.replace("snapshots = 40", "snapshots = 4").replace("history_rows = 2000",
                                                                        "history_rows = 3000")
        out.append(text[:text.index("[averaging]")] if "[averaging]" in text else text)
    for text in out:  # every length of the 40 mm block replaced
        for old in ("0.0385", "0.041,", "cutting_block_2d", "duration = 0.026"):
            assert old not in text, old
    return out


t0 = time.time()
paths = {s: block(s) for s in SEEDS}
jobs = {}
with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
    for s in SEEDS:
        dem, hyb = cases(paths[s])
        tag = "_deep" if DEEP else ""
        jobs[(s, "dem")] = pool.submit(run_or_reuse, LITHOS, OUT, dem, f"dem_seed{s}{tag}", 1)
        jobs[(s, "hyb")] = pool.submit(run_or_reuse, LITHOS, OUT, hyb, f"hybrid_seed{s}{tag}", 1)
    res = {k: f.result() for k, f in jobs.items()}

KEYS = ["mean_cutting_force_n_per_m", "mean_cutting_force_ci95_n_per_m", "batches_valid",
        "cutting_force_std_n_per_m", "dominant_frequency_hz", "frequency_resolution_hz", "chip_spacing_m",
        "mean_normal_force_n_per_m", "steady_travel_m", "bonds_broken", "particles", "elements", "steps",
        "energy_balance_error", "wall_time_s"]
for (s, m), r in sorted(res.items()):
    print(f"seed {s} {m}:", {k: (round(r[k], 5) if isinstance(r.get(k), float) else r.get(k)) for k in KEYS})
fd = [res[(s, "dem")]["mean_cutting_force_n_per_m"] for s in SEEDS]
fh = [res[(s, "hyb")]["mean_cutting_force_n_per_m"] for s in SEEDS]
diff = [h - d for d, h in zip(fd, fh)]
mean_d, sd = statistics.mean(diff), statistics.stdev(diff)
half = T90 * sd / math.sqrt(len(diff))
ref = statistics.mean(fd)
print(f"mean cutting force: all-particle {[round(x) for x in fd]} (mean {ref:.0f} N/m), "
      f"hybrid {[round(x) for x in fh]} (mean {statistics.mean(fh):.0f} N/m)")
print(f"paired difference {mean_d:+.0f} N/m, 90 % interval [{mean_d - half:+.0f}, {mean_d + half:+.0f}] N/m = "
      f"[{100 * (mean_d - half) / ref:+.1f} %, {100 * (mean_d + half) / ref:+.1f} %] of the all-particle mean; "
      f"equivalent within 15 %: {abs(mean_d) + half <= 0.15 * ref}")
print(f"paired differences by seed {[round(x) for x in diff]}, standard deviation {sd:.0f} N/m; seeds for a "
      f"half-width of 15 % at this spread: about {math.ceil((1.7 * sd / (0.15 * ref)) ** 2)}")
sds = [res[(s, "hyb")]["cutting_force_std_n_per_m"] / res[(s, "dem")]["cutting_force_std_n_per_m"] for s in SEEDS]
print(f"standard deviation ratio hybrid / all-particle: {[round(x, 3) for x in sds]}")
for s in SEEDS:
    d, h = res[(s, "dem")], res[(s, "hyb")]
    print(f"seed {s}: dominant frequency {d['dominant_frequency_hz']:.0f} against {h['dominant_frequency_hz']:.0f} Hz "
          f"(resolution {d['frequency_resolution_hz']:.0f} Hz), chip spacing {1e3 * d['chip_spacing_m']:.2f} against "
          f"{1e3 * h['chip_spacing_m']:.2f} mm; steady travel {1e3 * d['steady_travel_m']:.1f} mm, "
          f"chip cycles {d['steady_travel_m'] / d['chip_spacing_m']:.0f} and {h['steady_travel_m'] / h['chip_spacing_m']:.0f}")
for s in SEEDS:
    for m, name in (("dem", "dem"), ("hyb", "hybrid")):
        tag = "_deep" if DEEP else ""
        with open(os.path.join(OUT, f"{name}_seed{s}{tag}", "out", "bond_breaks.csv")) as f:
            ys = [float(r["y"]) for r in csv.DictReader(f)]
        base = 0.012 if DEEP else 0.007
        print(f"seed {s} {m}: {len(ys)} bonds broken, {sum(y < base for y in ys)} below the overlap's top "
              f"({1e3 * base:.0f} mm), the deepest at {1e3 * min(ys):.2f} mm")
    # the paper's Fig. 25: both models' cutting force on one picture
    tag = "_deep" if DEEP else ""
    subprocess.run([LITHOS, "compare-cuts", f"all-particle={os.path.join(OUT, f'dem_seed{s}{tag}', 'out')}",
                    f"hybrid={os.path.join(OUT, f'hybrid_seed{s}{tag}', 'out')}", "--out",
                    os.path.join(OUT, f"cutting_forces_seed{s}{tag}.png")], check=True, stdout=subprocess.DEVNULL)
print(f"wall time {time.time() - t0:.0f} s")
