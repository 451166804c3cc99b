#!/usr/bin/env python3
"""Reproduction of the paper's Sec. 6 with lithos: five seeds of the 50 x 50 mm sample and of
the 50 mm Brazilian disc, and a one-at-a-time sensitivity study on seed 1.

    cargo build --release
    python3 examples/full/paper_sec6_study.py [--out DIR] [--seeds 5] [--no-sensitivity]

Every run is an ordinary `lithos run CASE --out DIR`: the specimen cases are
examples/full/paper_sample_2d.toml and examples/full/paper_disc_2d.toml with their seed
changed, the tests examples/ucs_paper_2d.toml and examples/brazilian_paper_2d.toml reading
those specimens, the sensitivity runs the same UCS case with one key changed. The tables are
printed as Markdown and written to DIR/sec6_tables.md; each run's summary.json stays in
its folder, and a run already made there from the same case text is read back (so the study
can be resumed). Its last part fits the bonding gap to the paper's E on seed 1 and reruns
every seed's tests at that gap (`--no-calibration` skips it). Measured wall time, 2 cores:
about 10 minutes for all of it (specimens 10 x 8 s, tests 10 x 10-20 s, sensitivity 8 x 15 s,
calibration 3 x 20 s and 5 x 30 s).
"""
import argparse, json, math, os, re, subprocess, sys, time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LITHOS = os.path.join(ROOT, 'target', 'release', 'lithos')
PAPER = {'E': 18000e6, 'nu': 0.20, 'ucs': 116e6, 'sigma_t': 16.8e6, 'peak_bz': 1.319e6}


def run(case_text, name, out):
    """Writes the case text beside its output folder and runs it; returns its summary."""
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    case = os.path.join(d, 'case.toml')
    done = os.path.join(d, 'out', 'summary.json')
    # a run already made from the same case text is read back, not repeated
    if os.path.exists(done) and os.path.exists(case):
        with open(case) as f:
            if f.read() == case_text:
                with open(done) as g:
                    s = json.load(g)
                s['_wall'] = s.get('wall_time_s', 0.0)
                print(f'{name}: done before', flush=True)
                return s
    with open(case, 'w') as f:
        f.write(case_text)
    t = time.time()
    r = subprocess.run([LITHOS, 'run', case, '--out', os.path.join(d, 'out'), '--quiet'],
                       capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f'{name} failed ({r.returncode}):\n{r.stderr}')
    with open(os.path.join(d, 'out', 'summary.json')) as f:
        s = json.load(f)
    s['_wall'] = time.time() - t
    print(f'{name}: {s["_wall"]:.0f} s', flush=True)
    return s


def read(path):
    with open(os.path.join(ROOT, path)) as f:
        return f.read()


def specimen(template, seed, name, out):
    text = re.sub(r'(?m)^seed = \d+', f'seed = {seed}', read(template))
    s = run(text, name, out)
    return s, os.path.join(out, name, 'out', 'specimen.xyzr')


def test_case(template, xyzr, replace=()):
    text = read(template)
    text = re.sub(r'path = "specimens/[^"]+"', f'path = "{xyzr}"', text)
    for a, b in replace:
        if a not in text:
            sys.exit(f'{template}: "{a}" not found')
        text = text.replace(a, b)
    return text


def mean_sd(xs):
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / max(len(xs) - 1, 1))
    return m, sd


def plane_strain(e2, nu2):
    """The 3D (plane-strain) reading of 2D in-plane constants: nu = nu2/(1+nu2),
    E = E2 (1 - nu^2)."""
    nu = nu2 / (1 + nu2)
    return e2 * (1 - nu * nu), nu


def with_gap(gap):
    return [('gap = 0.017', f'gap = {gap:.4f}')]


def calibrated_gap(rows, out):
    """The bonding gap as the one free parameter calibrated to the paper's E on seed 1 (secant
    iteration on E(gap), to 1 %), then every seed's UCS and Brazilian tests at that gap: E is
    then matched by construction, nu, UCS and sigma_t are predictions. Not the comparison's
    choice (that gap is fixed beforehand from the paper's porosity); a measure of what the
    model does once its network is as stiff as the paper's."""
    box1 = os.path.join(out, 'sample_1', 'out', 'specimen.xyzr')
    e_of = {}

    def e_at(gap):
        if gap not in e_of:
            s = run(test_case('examples/ucs_paper_2d.toml', box1, with_gap(gap)),
                    f'calibration_gap_{gap:.4f}', out)
            e_of[gap] = s['youngs_modulus_pa']
        return e_of[gap]

    g0, g1 = 0.2, 0.3
    for _ in range(6):
        e0, e1 = e_at(g0), e_at(g1)
        if abs(e1 - PAPER['E']) < 0.01 * PAPER['E']:
            break
        g0, g1 = g1, round(g1 + (PAPER['E'] - e1) * (g1 - g0) / (e1 - e0), 4)
    gap = g1
    lines = ['', f'Bonding gap calibrated to E = 18 GPa on seed 1: {gap:.4f} of r_i + r_j '
             f'(E(gap) at ' + ', '.join(f'{g:.4f}: {e / 1e9:.2f} GPa' for g, e in sorted(e_of.items())) + ')',
             '',
             '| seed | Z_bond | E (GPa) | E_V (GPa) | nu in-plane | nu plane-strain | UCS (MPa) | '
             'sigma_t (MPa) | first 5 % central | at 0.8 post-peak within D/10 | RVE 5 mm dev. |',
             '|' + '---|' * 11]
    res = []
    for seed, _, _, _, _ in rows:
        box = os.path.join(out, f'sample_{seed}', 'out', 'specimen.xyzr')
        disc = os.path.join(out, f'disc_{seed}', 'out', 'specimen.xyzr')
        u = run(test_case('examples/ucs_paper_2d.toml', box, with_gap(gap)), f'ucs_gap_{seed}', out)
        b = run(test_case('examples/brazilian_paper_2d.toml', disc, with_gap(gap)),
                f'brazilian_gap_{seed}', out)
        res.append((u, b))
        lines.append(f'| {seed} | {u["z_bond"]:.2f} | {u["youngs_modulus_pa"] / 1e9:.2f} | '
                     f'{u["youngs_modulus_voigt_pa"] / 1e9:.2f} | {u["poisson_ratio"]:.3f} | '
                     f'{plane_strain(u["youngs_modulus_pa"], u["poisson_ratio"])[1]:.3f} | '
                     f'{u["peak_stress_pa"] / 1e6:.1f} | {b["tensile_strength_pa"] / 1e6:.2f} | '
                     f'{b["first_breaks_in_central_third_fraction"]:.2f} | '
                     f'{b["breaks_near_loaded_diameter_fraction"]:.2f} | '
                     f'{u["rve_to_platen_stress_deviation"]:.3f} |')
    col = lambda f: mean_sd([f(r) for r in res])
    lines.append('')
    lines.append('| quantity, calibrated gap | lithos, mean +- sd | paper | ours / paper |')
    lines.append('|---|---|---|---|')
    for name, f, p, unit in [
            ('E, in-plane (calibrated on seed 1)', lambda r: r[0]['youngs_modulus_pa'], PAPER['E'], 1e9),
            ('nu, in-plane', lambda r: r[0]['poisson_ratio'], PAPER['nu'], 1),
            ('nu, plane-strain reading',
             lambda r: plane_strain(r[0]['youngs_modulus_pa'], r[0]['poisson_ratio'])[1], PAPER['nu'], 1),
            ('UCS', lambda r: r[0]['peak_stress_pa'], PAPER['ucs'], 1e6),
            ('sigma_t', lambda r: r[1]['tensile_strength_pa'], PAPER['sigma_t'], 1e6)]:
        m, sd = col(f)
        u = {1e9: 'GPa', 1e6: 'MPa', 1: ''}[unit]
        lines.append(f'| {name} | {m / unit:.3g} +- {sd / unit:.2g} {u} | {p / unit:.3g} {u} | {m / p:.2f} |')
    m, sd = col(lambda r: r[0]['rve_to_platen_stress_deviation'])
    lines.append(f'| centre RVE (5 mm) vs platen stress | {m:.3f} +- {sd:.3f} | < 0.05 | |')
    m, sd = col(lambda r: r[1]['first_breaks_in_central_third_fraction'])
    lines.append(f'| first 5 % of the breaks in the central third | {m:.2f} +- {sd:.2f} | all | |')
    return lines


def main():
    a = argparse.ArgumentParser()
    a.add_argument('--out', default='sec6_study')
    a.add_argument('--seeds', type=int, default=5)
    a.add_argument('--no-sensitivity', action='store_true')
    a.add_argument('--no-calibration', action='store_true')
    o = a.parse_args()
    out = os.path.abspath(o.out)
    rows, lines = [], []
    for seed in range(1, o.seeds + 1):
        sb, box = specimen('examples/full/paper_sample_2d.toml', seed, f'sample_{seed}', out)
        sd, disc = specimen('examples/full/paper_disc_2d.toml', seed, f'disc_{seed}', out)
        u = run(test_case('examples/ucs_paper_2d.toml', box), f'ucs_{seed}', out)
        b = run(test_case('examples/brazilian_paper_2d.toml', disc), f'brazilian_{seed}', out)
        rows.append((seed, sb, sd, u, b))
    lines.append('| seed | discs | porosity | Z_bond | E (GPa) | E_V (GPa) | nu in-plane | UCS (MPa) | '
                 'sigma_t (MPa) | RVE 5 mm dev. | RVE 2.5 r_max dev. | UCS wall (s) | Brazilian wall (s) |')
    lines.append('|' + '---|' * 13)
    for seed, sb, sd, u, b in rows:
        lines.append(f'| {seed} | {sb["particles"]} | {sb["porosity"]:.4f} | {u["z_bond"]:.2f} | '
                     f'{u["youngs_modulus_pa"] / 1e9:.2f} | {u["youngs_modulus_voigt_pa"] / 1e9:.2f} | '
                     f'{u["poisson_ratio"]:.3f} | {u["peak_stress_pa"] / 1e6:.1f} | '
                     f'{b["tensile_strength_pa"] / 1e6:.2f} | {u["rve_to_platen_stress_deviation"]:.3f} | '
                     f'{u["rve_paper_to_platen_stress_deviation"]:.3f} | {u["wall_time_s"]:.0f} | '
                     f'{b["wall_time_s"]:.0f} |')
    col = lambda f: mean_sd([f(r) for r in rows])
    e, nu, ucs = col(lambda r: r[3]['youngs_modulus_pa']), col(lambda r: r[3]['poisson_ratio']), \
        col(lambda r: r[3]['peak_stress_pa'])
    st = col(lambda r: r[4]['tensile_strength_pa'])
    eps, nups = col(lambda r: plane_strain(r[3]['youngs_modulus_pa'], r[3]['poisson_ratio'])[0]), \
        col(lambda r: plane_strain(r[3]['youngs_modulus_pa'], r[3]['poisson_ratio'])[1])
    dev5, dev25 = col(lambda r: r[3]['rve_to_platen_stress_deviation']), \
        col(lambda r: r[3]['rve_paper_to_platen_stress_deviation'])
    lines.append('')
    lines.append('| quantity | lithos, mean +- sd of the seeds | paper | ours / paper |')
    lines.append('|---|---|---|---|')
    for name, (m, s), p, unit in [('E, in-plane', e, PAPER['E'], 1e9), ('E, plane-strain reading', eps, PAPER['E'], 1e9),
                                  ('nu, in-plane', nu, PAPER['nu'], 1), ('nu, plane-strain reading', nups, PAPER['nu'], 1),
                                  ('UCS', ucs, PAPER['ucs'], 1e6), ('sigma_t', st, PAPER['sigma_t'], 1e6)]:
        u = {1e9: 'GPa', 1e6: 'MPa', 1: ''}[unit]
        lines.append(f'| {name} | {m / unit:.3g} +- {s / unit:.2g} {u} | {p / unit:.3g} {u} | {m / p:.2f} |')
    lines.append(f'| centre RVE (5 mm) vs platen stress, 20-80 % of the peak | {dev5[0]:.3f} +- {dev5[1]:.3f} | < 0.05 | |')
    lines.append(f'| centre RVE (2.5 r_max) vs platen stress | {dev25[0]:.3f} +- {dev25[1]:.3f} | | |')
    # size effect: the test suite's small specimens with the same parameters and choices
    small_u = run(test_case('examples/ucs_paper_2d.toml',
                            os.path.join(ROOT, 'examples/specimens/ucs_10x20_2d.xyzr'),
                            [('rve_radius = 0.005', 'rve_radius = 0.0025')]), 'small_ucs', out)
    small_b = run(test_case('examples/brazilian_paper_2d.toml',
                            os.path.join(ROOT, 'examples/specimens/disc_20_2d.xyzr')), 'small_brazilian', out)
    lines.append('')
    lines.append('| specimen | discs | Z_bond | E (GPa) | nu | UCS (MPa) | sigma_t (MPa) |')
    lines.append('|---|---|---|---|---|---|---|')
    lines.append(f'| small: UCS 10 x 20 mm, disc 20 mm | {small_u["particles"]} / {small_b["particles"]} | '
                 f'{small_u["z_bond"]:.2f} | {small_u["youngs_modulus_pa"] / 1e9:.2f} | '
                 f'{small_u["poisson_ratio"]:.3f} | {small_u["peak_stress_pa"] / 1e6:.1f} | '
                 f'{small_b["tensile_strength_pa"] / 1e6:.2f} |')
    lines.append(f'| paper size: 50 x 50 mm, disc 50 mm (mean of the seeds) | {rows[0][3]["particles"]} / '
                 f'{rows[0][4]["particles"]} | {col(lambda r: r[3]["z_bond"])[0]:.2f} | {e[0] / 1e9:.2f} | '
                 f'{nu[0]:.3f} | {ucs[0] / 1e6:.1f} | {st[0] / 1e6:.2f} |')
    if not o.no_sensitivity:
        box = os.path.join(out, 'sample_1', 'out', 'specimen.xyzr')
        base = rows[0][3]
        v0 = base['platen_velocity_m_per_s']
        variants = [
            ('bonding gap 0', [('gap = 0.017', 'gap = 0.0')]),
            ('bonding gap 0.05', [('gap = 0.017', 'gap = 0.05')]),
            ('bonding gap 0.10', [('gap = 0.017', 'gap = 0.10')]),
            ('alpha 0.02', [('alpha_t = 0.1\nalpha_r = 0.1', 'alpha_t = 0.02\nalpha_r = 0.02')]),
            ('alpha 0.5', [('alpha_t = 0.1\nalpha_r = 0.1', 'alpha_t = 0.5\nalpha_r = 0.5')]),
            ('platen friction 0', [('[test]\n', '[test]\nplaten_friction = 0.0\n')]),
            ('platen friction 0.2', [('[test]\n', '[test]\nplaten_friction = 0.2\n')]),
            ('speed v0 / 2', [('[test]\n', f'[test]\nplaten_velocity = {0.5 * v0}\n')]),
        ]
        lines.append('')
        lines.append('| variant (seed 1) | Z_bond | E (GPa) | E_V (GPa) | nu | UCS (MPa) | wall (s) |')
        lines.append('|---|---|---|---|---|---|---|')
        fmt = lambda name, s: (f'| {name} | {s["z_bond"]:.2f} | {s["youngs_modulus_pa"] / 1e9:.2f} | '
                               f'{s["youngs_modulus_voigt_pa"] / 1e9:.2f} | {s["poisson_ratio"]:.3f} | '
                               f'{s["peak_stress_pa"] / 1e6:.1f} | {s["wall_time_s"]:.0f} |')
        lines.append(fmt('as chosen (gap 0.017, alpha 0.1, platen friction 0.839, v0)', base))
        for k, (name, rep) in enumerate(variants):
            s = run(test_case('examples/ucs_paper_2d.toml', box, rep), f'sensitivity_{k}', out)
            lines.append(fmt(name, s))
    if not o.no_calibration:
        lines += calibrated_gap(rows, out)
    text = '\n'.join(lines) + '\n'
    print(text)
    with open(os.path.join(out, 'sec6_tables.md'), 'w') as f:
        f.write(text)


if __name__ == '__main__':
    main()
