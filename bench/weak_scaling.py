#!/usr/bin/env python3
"""Weak scaling of a split run on this machine: each rank keeps the work of the one-process
run while the model grows with the ranks.

    python3 bench/weak_scaling.py [--lithos target/release/lithos] [--rounds 3] [--out out/weak]

The lithos binary must be built with the `mpi` feature (cargo build --release --features mpi)
and Open MPI installed. Workloads, written into OUT/data/gen from the states shipped in
crates/lithos/bench-data:
- B1_s (12,167 spheres, 2000 steps) on one process against B1_w2, B1_s tiled twice along z
  (24,334 spheres; the frozen shell by the shared rule on the tiled box), on 2 processes;
- B2 (10,636 bonded spheres between platens, 1000 steps) on one process against B2_w2, two
  copies of the B2 specimen side by side along x (21,272 spheres, the same platens), on 2.
Every process runs one thread. As the machine's own ceiling, two independent one-process runs
of the small workload at once (no messages, the cores and caches shared as in the split run).
The rounds are interleaved (each run once before any twice); each figure is the fastest round.
Printed: the CPU model, each run's wall time of the step loop, particles and pairs per rank,
and the weak efficiency t(1 process, N) / t(2 processes, 2N), also against the two
independent runs (the slower of the pair).
"""
import argparse, json, os, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import compare  # noqa: E402  (the shipped states and the B1 tiling rule)


def write_b2_twice(gen):
    """Two copies of the B2 specimen, the second shifted along x by the box's length."""
    xyzr, bonds = compare.shipped("B2.xyzr"), compare.shipped("B2.bonds")
    head = xyzr.splitlines()[0].split()
    box = [float(v) for v in head[2:8]]
    shift = box[1] - box[0]
    atoms = [[float(v) for v in r[:4]] for r in compare.rows_of(xyzr)]
    bl = [(int(a), int(b), d) for a, b, d in compare.rows_of(bonds)]
    n = len(atoms)
    box[1] += shift
    with open(os.path.join(gen, "B2_w2.xyzr"), "w") as f:
        f.write("# box %s  platens at zlo,zhi; columns x y z r\n" % " ".join("%.9e" % v for v in box))
        for c in range(2):
            f.writelines("%.9e %.9e %.9e %.9e\n" % (x + c * shift, y, z, r) for x, y, z, r in atoms)
    with open(os.path.join(gen, "B2_w2.bonds"), "w") as f:
        for c in range(2):
            f.writelines("%d %d %s\n" % (a + c * n, b + c * n, d) for a, b, d in bl)


def bench(lithos, data, workload, np):
    cmd = ([] if np == 1 else ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(np)])
    cmd += [lithos, "--threads", "1", "bench", "--data", data, "--workloads", workload]
    out = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1",
                                                                          OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1"))
    if out.returncode != 0:
        sys.exit("error: %s exited with %d: %s" % (" ".join(cmd), out.returncode, out.stderr[-400:]))
    return json.loads([l for l in out.stdout.splitlines() if l.startswith("{")][-1])


def concurrent(lithos, data, workload):
    """Two one-process runs of `workload` at once: the slower one's result."""
    cmd = [lithos, "--threads", "1", "bench", "--data", data, "--workloads", workload]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = []
    for p in procs:
        out, err = p.communicate()
        if p.returncode != 0:
            sys.exit("error: %s exited with %d: %s" % (" ".join(cmd), p.returncode, err[-400:]))
        results.append(json.loads([l for l in out.splitlines() if l.startswith("{")][-1]))
    return max(results, key=lambda r: r["seconds"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lithos", default=os.path.join(ROOT, "target", "release", "lithos"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", default=os.path.join("out", "weak"))
    a = ap.parse_args()
    data = os.path.abspath(os.path.join(a.out, "data"))
    gen = os.path.join(data, "gen")
    os.makedirs(gen, exist_ok=True)
    compare.write_b1(gen, "B1_s", 1)
    compare.write_b1(gen, "B1_w2", (1, 1, 2))
    compare.write_bonded(gen, "B2")
    write_b2_twice(gen)
    # (processes 0: two independent one-process runs at once)
    runs = [("B1_s", 1), ("B1_s", 0), ("B1_w2", 2), ("B2", 1), ("B2", 0), ("B2_w2", 2)]
    best = {}
    for _ in range(a.rounds):
        for w, np in runs:
            r = concurrent(a.lithos, data, w) if np == 0 else bench(a.lithos, data, w, np)
            if (w, np) not in best or r["seconds"] < best[(w, np)]["seconds"]:
                best[(w, np)] = r
    print("CPU: %s; one thread a process; the fastest of %d rounds" % (compare.cpu_model(), a.rounds))
    print("| workload | processes | particles | steps | loop wall time (s) | particles a rank | pairs a rank |")
    print("|---|---|---|---|---|---|---|")
    for (w, np), r in best.items():
        shown = "1 (two at once)" if np == 0 else str(np)
        print("| %s | %s | %d | %d | %.3f | %s | %s |" % (w, shown, r["particles"], r["steps"], r["seconds"],
              ", ".join(map(str, r.get("rank_particles", [r["particles"]]))),
              ", ".join(map(str, r.get("rank_pairs", [r["listed_pairs"]])))))
    for small, big in (("B1_s", "B1_w2"), ("B2", "B2_w2")):
        t1, t0, t2 = (best[k]["seconds"] for k in ((small, 1), (small, 0), (big, 2)))
        print("weak efficiency %s -> %s on 2 processes: %.2f (against two independent runs at once: %.2f)"
              % (small, big, t1 / t2, t0 / t2))


if __name__ == "__main__":
    main()
