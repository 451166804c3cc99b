#!/usr/bin/env python3
"""The dimensionless relationships of eqs. (57)-(59) on the calibration's packing at the
paper's size: the 50 x 50 mm sample (examples/specimens/paper_sample_2d.xyzr, 4996 discs) with
the parameters the paper-size calibration found (examples/full/calibrate_paper_2d.toml, 5
seeds: k_n = 1.626e10 Pa, k_s/k_n = 0.2632, R_n = R_s = 3.286e4 N/m, gap 0.27).

    cargo build --release
    python3 examples/full/paper_dimensionless_study.py [--out DIR]

Five UCS runs and two Brazilian ones, each an ordinary `lithos run`: the base, the springs doubled, the strengths
doubled, every length x 3 with the strengths x 3, and every length x 3 alone; the 50 mm disc and the same x 3 with the strengths x 3. Prints the
ratios as a Markdown table (docs/verification.md, "Calibration"). Wall time 67 s on 2 cores.
"""
import argparse, json, os, subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LITHOS = os.path.join(ROOT, 'target', 'release', 'lithos')
SPECIMEN = os.path.join(ROOT, 'examples', 'specimens', 'paper_sample_2d.xyzr')
DISC = os.path.join(ROOT, 'examples', 'specimens', 'paper_disc_50_2d.xyzr')
KN, KS_KN, RN = 1.626e10, 0.2632, 3.286e4


def case(kn, rn, specimen, job='ucs'):
    return f'''job = "{job}"
dimension = 2
[output]
snapshots = 0
vtu = false
[contact]
kn = {kn!r}
kt = {KS_KN * kn!r}
friction = 0.839
[bonds]
gap = 0.27
kn = {kn!r}
kt = {KS_KN * kn!r}
strength_normal = {rn!r}
strength_tangential = {rn!r}
[damping]
alpha_t = 0.1
alpha_r = 0.1
[[particles]]
kind = "file"
path = "{specimen}"
density = 2600.0
[test]
'''


def run(out, name, text):
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    path = os.path.join(d, 'case.toml')
    with open(path, 'w') as f:
        f.write(text)
    subprocess.run([LITHOS, 'run', path, '--out', os.path.join(d, 'out'), '--quiet'], check=True)
    with open(os.path.join(d, 'out', 'summary.json')) as f:
        s = json.load(f)
    if 'tensile_strength_pa' in s:
        return s['tensile_strength_pa']
    return s['youngs_modulus_pa'], s['poisson_ratio'], s['peak_stress_pa']


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--out', default='out/paper_dimensionless')
    out = os.path.abspath(ap.parse_args().out)
    os.makedirs(out, exist_ok=True)

    def scale(src, name):
        p = os.path.join(out, name)
        with open(src) as f, open(p, 'w') as g:
            for line in f:
                if line.startswith('#') or not line.strip():
                    g.write(line)
                else:
                    g.write(' '.join(f'{float(x) * 3:.15e}' for x in line.split()) + '\n')
        return p
    scaled = scale(SPECIMEN, 'scaled_x3.xyzr')
    disc = scale(DISC, 'disc_scaled_x3.xyzr')
    base = run(out, 'base', case(KN, RN, SPECIMEN))
    stiff = run(out, 'springs_x2', case(2 * KN, RN, SPECIMEN))
    strong = run(out, 'strengths_x2', case(KN, 2 * RN, SPECIMEN))
    large = run(out, 'lengths_x3_strengths_x3', case(KN, 3 * RN, scaled))
    large_weak = run(out, 'lengths_x3', case(KN, RN, scaled))
    st = run(out, 'brazilian', case(KN, RN, DISC, 'brazilian'))
    st_large = run(out, 'brazilian_lengths_x3_strengths_x3', case(KN, 3 * RN, disc, 'brazilian'))
    print('| change | requirement | measured |\n|---|---|---|')
    print(f'| springs x 2: E ratio / 2; nu change | 0.5 %; 0.002 | '
          f'{stiff[0] / base[0] / 2 - 1:+.2e}; {stiff[1] - base[1]:+.4f} |')
    print(f'| strengths x 2: UCS ratio / 2 | 8 % | {strong[2] / base[2] / 2 - 1:+.2e} |')
    print(f'| lengths x 3, strengths x 3: E, nu, UCS | 0.5 %, 0.002, 0.5 % | '
          f'{large[0] / base[0] - 1:+.1e}, {large[1] - base[1]:+.4f}, {large[2] / base[2] - 1:+.1e} |')
    print(f'| lengths x 3, strengths x 3: sigma_t (Brazilian, 50 mm disc) | 0.5 % | {st_large / st - 1:+.1e} |')
    print(f'| lengths x 3: UCS ratio x 3 | 5 % | {3 * large_weak[2] / base[2] - 1:+.2e} |')
    print(f'\nbase: E {base[0]:.4e} Pa, nu {base[1]:.4f}, UCS {base[2]:.4e} Pa')


if __name__ == '__main__':
    main()
