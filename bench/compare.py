#!/usr/bin/env python3
"""Side-by-side speed of lithos and the installed peer codes on the shared workloads.

    python3 bench/compare.py [--lithos target/release/lithos] [--workloads B1_s,B1_l,B2,B3]
                             [--threads 1,2] [--repeat 3] [--peers lammps,liggghts,yade,calculix]
                             [--out out/compare]

Every workload state is written from the states shipped in crates/lithos/bench-data (B1_l,
B1_t4 and B1_t5 are the 2 x 2 x 2, 4 x 4 x 4 and 5 x 5 x 5 tilings of B1_s, made by the rule of the shared
benchmark folder: spheres within 2.2 mm of the tiled box's faces frozen), so the script runs
from a clone. It runs lithos and every installed peer in turn on each workload, interleaved
(repeat k of every code before repeat k + 1 of any), and prints a table: code, version,
workload, N, steps, threads, the fastest and all repeats in microseconds per particle-step
(F1: nanoseconds per element-step), the fastest per mobile particle-step (the frozen shell
left out: its share shrinks as the tiling grows), contacts per mobile particle at the end,
peak memory (MiB and bytes per particle), each code's ratio to the fastest peer, with the CPU
model and the load average before and after; then each code's spread of the cost per mobile
particle-step over the B1 tilings that ran (the linear-cost goal). A peer that is not
installed is skipped with a note.

Workloads: B1_s (12,167 spheres, 2000 steps), B1_l (97,336, 500), B1_t4 (778,688, 100),
B1_t5 (1,520,875, 50),
B2 (bonded 3D, 10,636, 1000), B3 (bonded 2D, 100,465, 1000), F1_H8 (100,000 hexahedra;
lithos 200 steps, CalculiX C3D8 timed by the difference of 20 and 60 increments, its set-up
excluded), F1_H8_1pt (lithos' one-point hexahedra; no peer). Peers: LAMMPS (`lmp`, B1 and
the B2/B3 proxies: central springs that never break), LIGGGHTS (B1), Yade (B1_s, B1_l, B2;
at 5-10 times lithos' time per particle-step B1_t4 and B1_t5 would take it several minutes), CalculiX
(`ccx`, F1_H8). With more than one thread LAMMPS and LIGGGHTS run as MPI ranks, Yade and
CalculiX with OpenMP threads, lithos with its own threads.

Timed: the step loop only (set-up and file reading excluded), as each code reports it; all
particles counted, frozen ones included. Peak memory is the whole process's (set-up
included). Only ratios from one run of this script on one machine are comparable.
"""
import argparse, gzip, json, math, os, platform, re, shutil, statistics, subprocess, sys, time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHIPPED = os.path.join(ROOT, "crates", "lithos", "bench-data")
PEERS = os.path.join(HERE, "peers")
STEPS = {"B1_s": 2000, "B1_l": 500, "B1_t4": 100, "B1_t5": 50, "B2": 1000, "B3": 1000, "F1_H8": 200, "F1_H8_1pt": 200}
TILES = {"B1_s": 1, "B1_l": 2, "B1_t4": 4, "B1_t5": 5}
# which peer runs which workload
PEER_WORKLOADS = {"lammps": {"B1_s", "B1_l", "B1_t4", "B1_t5", "B2", "B3"},
                  "liggghts": {"B1_s", "B1_l", "B1_t4", "B1_t5"},
                  "yade": {"B1_s", "B1_l", "B2"}, "calculix": {"F1_H8"}}  # Yade: B1_t4, B1_t5 left out (slow)
PEER_BINARY = {"lammps": "lmp", "liggghts": "liggghts", "yade": "yade", "calculix": "ccx"}
PEER_PACKAGE = {"lammps": "lammps", "liggghts": "liggghts", "yade": "yade", "calculix": "calculix-ccx"}
FROZEN_SHELL = 2.2e-3  # the shared rule: spheres whose centre is this close to a face are frozen
MARGIN = 1.2e-3        # the B1 box reaches this far beyond the tiled cell
BIN = 5e-8             # the proxies' rest-length bins (one bond type per bin)


def shipped(name):
    with gzip.open(os.path.join(SHIPPED, name + ".gz"), "rt") as f:
        return f.read()


def rows_of(text):
    return [l.split() for l in text.splitlines() if l.strip() and not l.startswith("#")]


def write_b1(gen, name, tiles):
    """B1_s tiled `tiles` times per axis (or (nx, ny, nz) times): the xyzr state and the
    LAMMPS data file."""
    t = tiles if isinstance(tiles, tuple) else (tiles,) * 3
    text = shipped("B1_s.xyzr")
    box = [float(v) for v in text.splitlines()[0].split()[2:8]]
    cell = box[1] - MARGIN  # the periodic cell, from 0
    base = [tuple(float(v) for v in r[:4]) for r in rows_of(text)]
    w = [n * cell for n in t]
    atoms = []
    for a in range(t[0]):
        for b in range(t[1]):
            for c in range(t[2]):
                for x, y, z, r in base:
                    p = (x + a * cell, y + b * cell, z + c * cell)
                    near = min(min(p[k], w[k] - p[k]) for k in range(3))
                    atoms.append(p + (r, int(near < FROZEN_SHELL)))
    bounds = tuple(v for k in range(3) for v in (-MARGIN, w[k] + MARGIN))
    with open(os.path.join(gen, name + ".xyzr"), "w") as f:
        if t == (1, 1, 1):
            f.write(text)  # the shipped file itself
        else:
            f.write("# box %.9e %.9e %.9e %.9e %.9e %.9e  columns: x y z r frozen\n" % bounds)
            f.writelines("%.9e %.9e %.9e %.9e %d\n" % a for a in atoms)
    with open(os.path.join(gen, name + ".data"), "w") as f:
        f.write("lithos B1 state %s (type 2: frozen shell)\n\n%d atoms\n2 atom types\n\n" % (name, len(atoms)))
        f.write("%.9e %.9e xlo xhi\n%.9e %.9e ylo yhi\n%.9e %.9e zlo zhi\n\nAtoms\n\n" % bounds)
        f.writelines("%d %d %.9e 2500 %.9e %.9e %.9e\n" % (k + 1, 1 + a[4], 2 * a[3], a[0], a[1], a[2])
                     for k, a in enumerate(atoms))
    return len(atoms)


def write_bonded(gen, name):
    """B2 or B3: the xyzr and bond files, the LAMMPS proxy's data file, bond coefficients
    (K = kn/2 = 5e5 per rest-length bin) and platen positions."""
    xyzr, bonds = shipped(name + ".xyzr"), shipped(name + ".bonds")
    for ext, text in ((".xyzr", xyzr), (".bonds", bonds)):
        with open(os.path.join(gen, name + ext), "w") as f:
            f.write(text)
    box = [float(v) for v in xyzr.splitlines()[0].split()[2:8]]
    atoms = [tuple(float(v) for v in r[:4]) for r in rows_of(xyzr)]
    bl = [(int(a), int(b), float(d)) for a, b, d in rows_of(bonds)]
    bins = sorted({round(d / BIN) for _, _, d in bl})
    tid = {b: k + 1 for k, b in enumerate(bins)}
    with open(os.path.join(gen, name + ".bondcoeffs"), "w") as f:
        f.writelines("bond_coeff %d 5e5 %.9e\n" % (tid[b], b * BIN) for b in bins)
    two_d = name == "B3"
    ax = 1 if two_d else 2  # the platens' axis
    lo, hi = box[2 * ax], box[2 * ax + 1]
    with open(os.path.join(gen, name + ".walls"), "w") as f:
        f.write("variable %slo index %.9e\nvariable H index %.9e\n" % ("y" if two_d else "z", lo, hi))
    ext = [(box[0], box[1]), (lo - 1e-3, hi + 1e-3), (-1e-3, 1e-3)] if two_d else \
        [(box[0], box[1]), (box[2], box[3]), (lo - 1e-3, hi + 1e-3)]
    with open(os.path.join(gen, name + ".data"), "w") as f:
        f.write("lithos %s bonded state\n\n%d atoms\n%d bonds\n1 atom types\n%d bond types\n\n"
                % (name, len(atoms), len(bl), len(bins)))
        f.write("%.9e %.9e xlo xhi\n%.9e %.9e ylo yhi\n%.9e %.9e zlo zhi\n\nAtoms # hybrid sphere bond\n\n"
                % (ext[0] + ext[1] + ext[2]))
        f.writelines("%d 1 %.9e %.9e %.9e %.9e 2500 1\n" % (k + 1, x, y, z, 2 * r) for k, (x, y, z, r) in enumerate(atoms))
        f.write("\nBonds\n\n")
        f.writelines("%d %d %d %d\n" % (k + 1, tid[round(d / BIN)], a + 1, b + 1) for k, (a, b, d) in enumerate(bl))
    return len(atoms)


def write_f1(work, ninc):
    """The F1 block for CalculiX: 50 x 50 x 40 C3D8 of 1 mm, steel, bottom face fixed, every
    other node at 1 m/s towards it, explicit dynamics with the fixed step 1e-7 s."""
    nx, ny, nz, h, dt = 50, 50, 40, 1e-3, 1e-7
    mesh = os.path.join(work, "F1_C3D8.msh")
    nid = lambda i, j, k: 1 + i + (nx + 1) * (j + (ny + 1) * k)
    if not os.path.exists(mesh):
        out = ["*NODE, NSET=NALL"]
        out += ["%d,%.6e,%.6e,%.6e" % (nid(i, j, k), i * h, j * h, k * h)
                for k in range(nz + 1) for j in range(ny + 1) for i in range(nx + 1)]
        out.append("*ELEMENT, TYPE=C3D8, ELSET=EALL")
        e = 0
        for k in range(nz):
            for j in range(ny):
                for i in range(nx):
                    e += 1
                    c = (nid(i, j, k), nid(i + 1, j, k), nid(i + 1, j + 1, k), nid(i, j + 1, k),
                         nid(i, j, k + 1), nid(i + 1, j, k + 1), nid(i + 1, j + 1, k + 1), nid(i, j + 1, k + 1))
                    out.append("%d,%s" % (e, ",".join(map(str, c))))
        fixed = [nid(i, j, 0) for j in range(ny + 1) for i in range(nx + 1)]
        moving = list(range(fixed[-1] + 1, nid(nx, ny, nz) + 1))
        for name, ids in (("NFIX", fixed), ("NMOVE", moving), ("NPROBE", [nid(nx // 2, ny // 2, nz)])):
            out.append("*NSET, NSET=%s" % name)
            out += [",".join(map(str, ids[q:q + 16])) for q in range(0, len(ids), 16)]
        with open(mesh, "w") as f:
            f.write("\n".join(out) + "\n")
    deck = "F1_C3D8_n%d" % ninc
    with open(os.path.join(work, deck + ".inp"), "w") as f:
        f.write("*INCLUDE, INPUT=F1_C3D8.msh\n*MATERIAL, NAME=STEEL\n*ELASTIC\n2.0e11, 0.3\n*DENSITY\n7800.\n"
                "*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL\n*BOUNDARY\nNFIX, 1, 3\n"
                "*INITIAL CONDITIONS, TYPE=VELOCITY\nNMOVE, 3, -1.0\n*STEP, INC=%d\n*DYNAMIC, EXPLICIT\n"
                "%g, %g, %g, %g\n*NODE PRINT, NSET=NPROBE, FREQUENCY=%d\nU\n*END STEP\n"
                % (10 * ninc, dt, ninc * dt, dt, dt, ninc))
    return deck


def mobile_count(gen, w):
    """Spheres of a B1 state not in the frozen shell (its fifth column 0); None otherwise."""
    if w not in TILES:
        return None
    with open(os.path.join(gen, w + ".xyzr")) as f:
        return sum(1 for l in f if l.strip() and not l.startswith("#") and int(l.split()[4]) == 0)


def run(cmd, cwd, log, env=None):
    """Runs `cmd`, its output into `log`; returns (output, peak resident memory in bytes, the
    largest of its processes' as GNU time reports it; None without /usr/bin/time). The
    resource usage of a child of this script would count this script's own memory at the
    fork, hence the separate program."""
    peak = log + ".rss"
    wrap = ["/usr/bin/time", "-f", "%M", "-o", peak] if os.path.exists("/usr/bin/time") else []
    with open(log, "w") as f:
        rc = subprocess.run(wrap + cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT, env=env).returncode
    text = open(log).read()
    if rc != 0:
        raise RuntimeError("%s exited with %d (log %s): %s" % (cmd[0], rc, log, text[-400:]))
    rss = None
    if wrap:
        kb = open(peak).read().split()
        rss = int(kb[-1]) * 1024 if kb else None
    return text, rss


def lammps_loop(text):
    m = re.findall(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    if not m:
        raise RuntimeError("no 'Loop time' line")
    wall, _, steps, atoms = m[-1]
    rows = re.findall(r"^\s*\d+\s+\d+\s+[\d.eE+-]+\s+([\d.eE+-]+)", text, re.M)
    return float(wall), int(atoms), int(steps), float(rows[-1]) if rows else None


def time_lithos(a, w, threads, gen, logdir, k):
    log = os.path.join(logdir, "lithos_%s_t%d_r%d.log" % (w, threads, k))
    text, rss = run([a.lithos, "--threads", str(threads), "bench", "--data", os.path.dirname(gen),
                     "--workloads", w, "--steps", str(STEPS[w])], ROOT, log)
    r = json.loads([l for l in text.splitlines() if l.startswith("{")][-1])
    if w.startswith("F1"):
        return dict(value=r["ns_per_element_step"], n=r["elements"], steps=r["steps"], rss=rss)
    return dict(value=r["us_per_particle_step"], n=r["particles"], steps=r["steps"], rss=rss,
                contacts=r.get("contacts_per_mobile_particle"))


def time_peer(a, peer, w, threads, gen, logdir, k):
    tag = "%s_%s_t%d_r%d" % (peer, w, threads, k)
    log = os.path.join(logdir, tag + ".log")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    mpi = ["mpirun", "--allow-run-as-root", "-np", str(threads)] if threads > 1 else []
    if peer in ("lammps", "liggghts"):
        deck = os.path.join(PEERS, "%s_%s.in" % (peer, "B1" if w.startswith("B1") else w))
        lg = os.path.join(logdir, tag + ".lammpslog")
        _, rss = run(mpi + [PEER_BINARY[peer], "-in", deck, "-var", "data", gen, "-var", "state", w,
                            "-var", "nsteps", str(STEPS[w]), "-screen", "none", "-log", lg], PEERS, log, env)
        wall, n, steps, z = lammps_loop(open(lg).read())
        return dict(value=wall * 1e6 / (n * steps), n=n, steps=steps, rss=rss, contacts=z)
    if peer == "yade":
        script = os.path.join(PEERS, "yade_%s.py" % ("B1" if w.startswith("B1") else w))
        text, rss = run(["yade", "-n", "-j", str(threads), "-x", script, gen, w, str(STEPS[w])], PEERS, log, env)
        kv = dict(x.split("=", 1) for x in re.search(r"RESULT (.*)", text).group(1).split())
        n, steps = int(kv["N"]), int(kv["steps"])
        return dict(value=float(kv["wall"]) * 1e6 / (n * steps), n=n, steps=steps, rss=rss,
                    contacts=float(kv["contacts"]) if "contacts" in kv else None)
    if peer == "calculix":
        work = os.path.join(os.path.dirname(gen), "ccx")
        os.makedirs(work, exist_ok=True)
        env["OMP_NUM_THREADS"] = str(threads)
        walls, rss = {}, None
        for ninc in (20, 60):
            deck = write_f1(work, ninc)
            text, m = run(["ccx", "-i", deck], work, os.path.join(logdir, "%s_n%d.log" % (tag, ninc)), env)
            walls[ninc] = float(re.search(r"Total CalculiX Time: ([\d.]+)", text).group(1))
            rss = max(rss or 0, m or 0) or None
            for ext in (".frd", ".dat", ".cvg", ".sta"):
                if os.path.exists(os.path.join(work, deck + ext)):
                    os.remove(os.path.join(work, deck + ext))
        return dict(value=(walls[60] - walls[20]) / 40 / 1e5 * 1e9, n=100000, steps=40, rss=rss)
    raise ValueError(peer)


def version(code, lithos):
    if code == "lithos":
        return subprocess.run([lithos, "--version"], capture_output=True, text=True).stdout.split()[-1]
    r = subprocess.run(["dpkg-query", "-W", "-f=${Version}", PEER_PACKAGE[code]], capture_output=True, text=True)
    return r.stdout.strip() or "unknown"


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lithos", default=os.path.join(ROOT, "target", "release", "lithos"))
    ap.add_argument("--workloads", default="B1_s,B1_l,B2,B3")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--peers", default="lammps,liggghts,yade,calculix")
    ap.add_argument("--out", default=os.path.join("out", "compare"))
    a = ap.parse_args()
    workloads = a.workloads.split(",")
    for w in workloads:
        if w not in STEPS:
            sys.exit("error: --workloads: unknown %r; known: %s" % (w, ", ".join(STEPS)))
    threads = [int(t) for t in a.threads.split(",")]
    if not os.path.exists(a.lithos):
        sys.exit("error: --lithos: %s does not exist (cargo build --release)" % a.lithos)
    peers = []
    for p in a.peers.split(","):
        if p not in PEER_BINARY:
            sys.exit("error: --peers: unknown %r; known: %s" % (p, ", ".join(PEER_BINARY)))
        if shutil.which(PEER_BINARY[p]) is None:
            print("note: %s is not installed (%s, Debian package %s): skipped" % (p, PEER_BINARY[p], PEER_PACKAGE[p]))
        elif any(w in PEER_WORKLOADS[p] for w in workloads):
            peers.append(p)
    if any(t > 1 for t in threads) and any(p in ("lammps", "liggghts") for p in peers) and not shutil.which("mpirun"):
        print("note: mpirun is not installed: LAMMPS and LIGGGHTS run on one rank only")
        threads_mpi = False
    else:
        threads_mpi = True
    gen = os.path.abspath(os.path.join(a.out, "data", "gen"))
    logdir = os.path.abspath(os.path.join(a.out, "logs"))
    os.makedirs(gen, exist_ok=True)
    os.makedirs(logdir, exist_ok=True)
    for w in workloads:
        if w in TILES and not os.path.exists(os.path.join(gen, w + ".data")):
            write_b1(gen, w, TILES[w])
        elif w in ("B2", "B3") and not os.path.exists(os.path.join(gen, w + ".data")):
            write_bonded(gen, w)
    mobile = {w: mobile_count(gen, w) for w in workloads}
    cpu = cpu_model()
    load0 = os.getloadavg()
    results = {}
    for k in range(1, a.repeat + 1):
        for w in workloads:
            for t in threads:
                for code in ["lithos"] + [p for p in peers if w in PEER_WORKLOADS[p]]:
                    if code in ("lammps", "liggghts") and t > 1 and not threads_mpi:
                        continue
                    try:
                        if code == "lithos":
                            r = time_lithos(a, w, t, gen, logdir, k)
                        else:
                            r = time_peer(a, code, w, t, gen, logdir, k)
                    except (RuntimeError, AttributeError, KeyError, ValueError) as e:
                        print("note: %s on %s, %d threads, repeat %d failed: %s" % (code, w, t, k, e))
                        continue
                    results.setdefault((w, t, code), []).append(r)
                    print("  %s %s t=%d repeat %d: %.4g" % (code, w, t, k, r["value"]), flush=True)
    load1 = os.getloadavg()
    rows = []
    for (w, t, code), rs in results.items():
        vals = [r["value"] for r in rs]
        n = rs[0]["n"]
        rss = max((r["rss"] for r in rs if r["rss"]), default=None)
        z = [r["contacts"] for r in rs if r.get("contacts") is not None]
        mob = mobile[w]
        rows.append(dict(workload=w, threads=t, code=code, version=version(code, a.lithos), n=n,
                         steps=rs[0]["steps"], min=min(vals), all=vals, mobile=mob,
                         min_per_mobile=min(vals) * n / mob if mob else None, contacts=z[-1] if z else None,
                         peak_mib=rss / 2 ** 20 if rss else None, bytes_per=rss / n if rss else None,
                         unit="ns per element-step" if w.startswith("F1") else "us per particle-step"))
    for r in rows:
        peer = [q["min"] for q in rows if q["workload"] == r["workload"] and q["threads"] == r["threads"]
                and q["code"] != "lithos"]
        r["ratio_to_fastest_peer"] = r["min"] / min(peer) if peer else None
        one = [q["min"] for q in rows if q["workload"] == r["workload"] and q["code"] == r["code"] and q["threads"] == 1]
        r["speedup_over_1_thread"] = one[0] / r["min"] if one else None
    rows.sort(key=lambda r: (list(STEPS).index(r["workload"]), r["threads"], r["code"] != "lithos", r["min"]))
    head = ["CPU: %s, %d logical cores; load average %.2f before, %.2f after (1 min)"
            % (cpu, os.cpu_count(), load0[0], load1[0]),
            "lithos %s; %d repeats, interleaved; %s" % (version("lithos", a.lithos), a.repeat,
                                                        time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))]
    table = ["| code | version | workload | N | steps | threads | min | all repeats | unit | per mobile particle | "
             "ratio to fastest peer | speed-up over 1 thread | contacts per mobile particle | peak MiB | B per particle |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        f = lambda v, p="%.3f": (p % v) if v is not None else ""
        table.append("| %s | %s | %s | %d | %d | %d | %.4g | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            r["code"], r["version"], r["workload"], r["n"], r["steps"], r["threads"], r["min"],
            " / ".join("%.4g" % v for v in r["all"]), r["unit"], f(r["min_per_mobile"], "%.4g"),
            f(r["ratio_to_fastest_peer"], "%.2f"),
            f(r["speedup_over_1_thread"], "%.2f"), f(r["contacts"], "%.2f"), f(r["peak_mib"], "%.0f"), f(r["bytes_per"], "%.0f")))
    # memory per particle without the fixed part (program, libraries): the growth of the peak
    # from the smallest to the largest B1 state that ran
    marg = []
    for code in sorted({r["code"] for r in rows}):
        b1 = sorted((r["n"], r["peak_mib"] * 2 ** 20, r["workload"]) for r in rows
                    if r["code"] == code and r["threads"] == 1 and r["workload"] in TILES and r["peak_mib"])
        if len(b1) >= 2 and b1[-1][0] > b1[0][0]:
            marg.append("%s %.0f B per particle (%s to %s)" % (code, (b1[-1][1] - b1[0][1]) / (b1[-1][0] - b1[0][0]),
                                                              b1[0][2], b1[-1][2]))
    if marg:
        table += ["", "Peak memory's growth per added particle, 1 thread: " + "; ".join(marg)]
    # the linear-cost goal: the cost per mobile particle-step from the smallest B1 state to the
    # largest, as the largest over the smallest of the tilings that ran
    lin = []
    for code in sorted({r["code"] for r in rows}):
        for t in threads:
            b1 = sorted((r["n"], r["min_per_mobile"], r["workload"]) for r in rows
                        if r["code"] == code and r["threads"] == t and r["workload"] in TILES)
            if len(b1) >= 2:
                c = [v for _, v, _ in b1]
                lin.append("%s %d thread%s: %s; largest / smallest %.3f" % (
                    code, t, "s" if t > 1 else "", ", ".join("%s %.4g" % (w, v) for _, v, w in b1),
                    max(c) / min(c)))
    if lin:
        table += ["", "Cost per mobile particle-step over the B1 tilings (us): " + "; ".join(lin)]
    text = "\n".join(head + [""] + table) + "\n"
    print("\n" + text)
    with open(os.path.join(a.out, "compare.md"), "w") as f:
        f.write(text)
    with open(os.path.join(a.out, "compare.json"), "w") as f:
        json.dump(dict(cpu=cpu, load=[load0, load1], rows=rows), f, indent=1)


if __name__ == "__main__":
    main()
