"""The Python module against the command line, against itself stepped otherwise, and against
the closed forms of a prescribed motion."""

import json
import math
import os
import signal
import threading

import numpy as np
import pytest

import lithos
from conftest import EXAMPLES

TIMING = {"wall_time_s", "loop_time_s", "stage_time_s", "threads"}


def physics(summary):
    """A summary without its timing keys (wall times, rates, thread count)."""
    return {k: v for k, v in summary.items() if k not in TIMING and not k.endswith("_per_s")}


def block(**values):
    """The bonded block compressed by a wall, shortened: 1 ms, no stop rule."""
    case = lithos.Case.from_file(EXAMPLES / "block_compression_2d.toml")
    return case.with_values({"time.duration": 1.0e-3, "stop": None, **values})


def write_case(case, path):
    path.write_text(case.toml)
    return path


def state_bits(sim):
    """Every number of the particles' state, as bytes."""
    return b"".join(
        np.ascontiguousarray(a).tobytes()
        for a in (sim.ids, sim.positions, sim.velocities, sim.angular_velocities, sim.forces)
    )


# --- the same outputs as the command line ---


@pytest.mark.parametrize("name", ["ucs_2d.toml", "bond_pull_2d.toml"])
def test_run_writes_the_cli_outputs(tmp_path, cli, name):
    case_path = EXAMPLES / name
    assert cli(case_path, tmp_path / "cli") == 0
    summary = lithos.Case.from_file(case_path).run(tmp_path / "py", threads=1)
    on_disk = json.loads((tmp_path / "py" / "summary.json").read_text())
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert physics(summary) == physics(on_disk) == physics(cli_summary)
    for f in ("history.csv", "bond_breaks.csv"):
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f


def test_simulation_reaches_the_cli_run(tmp_path, cli):
    case = block()
    assert cli(write_case(case, tmp_path / "case.toml"), tmp_path / "cli") == 0
    expected = json.loads((tmp_path / "cli" / "summary.json").read_text())
    sim = case.simulation()
    sim.step(expected["steps"])
    energy = sim.energy
    for k, v in expected["energy_j"].items():
        assert energy[k] == v, k
    assert sim.bonds_broken == expected["bonds_broken"] > 0
    assert sim.time == expected["simulated_time_s"]


def test_snapshots_are_the_cli_files(tmp_path, cli):
    case = block()
    assert cli(write_case(case, tmp_path / "case.toml"), tmp_path / "cli") == 0
    sim = case.simulation()
    total = math.ceil(1.0e-3 / sim.dt)
    every = total // case.to_dict()["output"]["snapshots"]
    sim.snapshot(tmp_path / "py")
    sim.step(every)
    sim.snapshot(tmp_path / "py")
    for f in ("vtk/particles_000001.vtu", "vtk/bonds_000001.vtu"):
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    pvd = (tmp_path / "py" / "particles.pvd").read_text()
    assert pvd.count("<DataSet") == 2
    rows = lithos.read_table(tmp_path / "py" / "history.csv")
    # a row is the energy level just completed: one step behind (as in the CLI's history.csv)
    assert list(rows["step"]) == [0.0, float(every - 1)]
    assert (tmp_path / "py" / "energy.png").exists()


def test_sweep_gives_each_cases_own_numbers(tmp_path, cli):
    base = lithos.Case.from_file(EXAMPLES / "ucs_2d.toml")
    cases = [base.with_values({"bonds.strength_normal": s}) for s in (2.0e5, 4.0e5)]
    swept = lithos.sweep(cases, [tmp_path / "a", tmp_path / "b"], workers=2)
    alone = [c.run(tmp_path / f"alone{k}", threads=1) for k, c in enumerate(cases)]
    assert [physics(s) for s in swept] == [physics(s) for s in alone]
    # and the command line's run of the first case's text
    case_file = tmp_path / "case.toml"
    case_file.write_text(cases[0].toml)
    (tmp_path / "specimens").symlink_to(EXAMPLES / "specimens")
    assert cli(case_file, tmp_path / "cli") == 0
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert physics(cli_summary) == physics(swept[0])
    assert (tmp_path / "cli" / "history.csv").read_bytes() == (
        tmp_path / "a" / "history.csv"
    ).read_bytes()
    # the stronger bonds carry a higher peak
    assert swept[1]["peak_stress_pa"] > 1.2 * swept[0]["peak_stress_pa"]


# --- stepping ---


def test_step_by_step_equals_continuous():
    a, b = block().simulation(), block().simulation(threads=1)
    a.step(600)
    for _ in range(6):
        b.step(100)
    assert a.steps == b.steps == 600
    assert state_bits(a) == state_bits(b)
    assert a.energy == b.energy


def test_views_share_the_worlds_memory():
    sim = block().simulation()
    x, v = sim.positions, sim.velocities
    assert x.shape == (len(sim), 2) and not x.flags.writeable
    with pytest.raises(ValueError):
        x[0, 0] = 1.0
    before = x.copy()
    sim.step(400)
    assert np.shares_memory(x, sim.positions)
    assert np.array_equal(x, sim.positions) and np.array_equal(v, sim.velocities)
    assert not np.array_equal(x, before)
    # a view outlives the Simulation object it came from
    del sim
    assert np.isfinite(x).all()


def test_hook_stops_a_run():
    sim = block().simulation()
    seen = []

    def hook(s):
        seen.append(s.steps)
        return s.bonds_broken >= 5

    status = sim.run(100000, hook=hook, every=50)
    assert status == "stopped"
    assert seen == list(range(50, sim.steps + 1, 50))
    assert sim.bonds_broken >= 5 and sim.steps % 50 == 0 and sim.steps < 100000
    # a hook's exception ends the run and reaches the caller
    with pytest.raises(ZeroDivisionError):
        sim.run(100, hook=lambda s: 1 / 0, every=10)


def test_prescribed_and_wall_velocities():
    case = lithos.Case.from_file(EXAMPLES / "bond_pull_2d.toml").with_values({"stop": None})
    sim = case.simulation()
    sim.step(200)  # past the 20 us ramp
    assert sim.time > 2.0e-5
    puller = 1
    k = int(np.flatnonzero(sim.ids == puller)[0])
    sim.set_prescribed_velocity([puller], [0.0, 0.03])
    x0 = sim.positions[k].copy()
    sim.step(10)
    dx = sim.positions[k] - x0
    assert dx == pytest.approx([0.0, 0.03 * 10 * sim.dt], rel=1e-12, abs=1e-18)
    with pytest.raises(ValueError, match="prescribed motion"):
        sim.set_prescribed_velocity([0], [0.0, 1.0])  # the fixed anchor
    with pytest.raises(ValueError, match="no particle has the id 7"):
        sim.set_prescribed_velocity([7], [0.0, 1.0])

    sim = block().simulation()
    sim.step(800)  # past the wall's 0.2 ms ramp
    top = [w for w in sim.walls if w["name"] == "top"][0]
    sim.set_wall_velocity("top", [0.0, -0.5])
    sim.step(20)
    moved = [w for w in sim.walls if w["name"] == "top"][0]
    dy = moved["displacement"][1] - top["displacement"][1]
    assert dy == pytest.approx(-0.5 * 20 * sim.dt, rel=1e-12)
    with pytest.raises(ValueError, match="no wall is named"):
        sim.set_wall_velocity("lid", [0.0, 0.0])
    with pytest.raises(ValueError, match="components"):
        sim.set_wall_velocity("top", [0.0, 0.0, 1.0])


def test_state_arrays_agree_with_each_other():
    sim = block().simulation()
    sim.step(2000)
    n = len(sim)
    assert sim.radii.shape == sim.masses.shape == (n,)
    # 2D discs per unit thickness: m = rho pi r^2 (the block's density)
    rho = sim.case.to_dict()["particles"][0]["density"]
    assert np.allclose(sim.masses, rho * np.pi * sim.radii**2, rtol=1e-14)
    e = sim.energy
    v = sim.velocities
    # the ledger's kinetic energy is at the level (time-centred), the view at the half step:
    # the two agree to the step's change (measured 0.7 %; a missing 1/2 is a factor 2)
    assert 0.5 * (sim.masses * (v**2).sum(axis=1)).sum() == pytest.approx(
        e["kinetic_translational"], rel=0.02
    )
    bonds = sim.bonds
    assert bonds["intact"].sum() == len(bonds["i"]) - sim.bonds_broken
    assert (bonds["normal_force"][~bonds["intact"]] == 0).all()
    # (eq. 50's values are checked against closed forms in the library's tests)
    stress = sim.stresses
    assert stress.shape == (n, 3, 3)
    assert (stress[:, 2, :] == 0).all() and (stress[:, :, 2] == 0).all()  # 2D: in plane
    # the body's mean stress, sum V_p sigma_p over its box, against the platens' mean stress
    # (the wall law's forces): equal in equilibrium; the block is loaded fast, so the
    # platens differ by 20 % and the two agree to 15 % (measured 8.4 %)
    x, r = sim.positions, sim.radii
    width = (x[:, 0] + r).max() - (x[:, 0] - r).min()
    height = (x[:, 1] + r).max() - (x[:, 1] - r).min()
    mean_syy = (np.pi * r**2 * stress[:, 1, 1]).sum() / (width * height)
    platens = [abs(w["force_on_particles"][1]) / width for w in sim.walls]
    assert mean_syy < 0
    assert -mean_syy == pytest.approx(np.mean(platens), rel=0.15)
    assert sim.fe_nodes is None and sim.fe_displacements is None


def test_finite_element_fields():
    case = lithos.Case.from_file(EXAMPLES / "wave_coupled_2d.toml")
    sim = case.simulation()
    u, v = sim.fe_displacements, sim.fe_velocities
    # step until the pulse (started in the particles) has entered the elements
    status = sim.run(20000, hook=lambda s: abs(u).max() > 1e-7, every=100)
    assert status == "stopped"
    nodes = sim.fe_nodes
    assert nodes.shape == u.shape and nodes.shape[1] == 2
    conn = sim.fe_connectivity
    assert conn.shape[1] == 4 and conn.max() == len(nodes) - 1
    s = sim.fe_stresses
    assert s.shape == (len(conn), 6) and abs(s).max() > 0
    # the central difference, read through the views: u^(n+1) = u^n + dt v^(n+1/2)
    u0 = u.copy()
    sim.step(1)
    assert np.allclose(u - u0, sim.dt * v, rtol=1e-12, atol=1e-12 * abs(u).max())


def test_three_dimensions():
    sim = lithos.Case.from_file(EXAMPLES / "settle_3d.toml").simulation()
    n = len(sim)
    z0 = sim.positions[np.argsort(sim.ids), 2]  # by id: a renumbering moves the rows
    sim.step(300)
    assert sim.positions.shape == sim.velocities.shape == sim.forces.shape == (n, 3)
    assert sim.angular_velocities.shape == sim.torques.shape == (n, 3)
    q = sim.orientations
    assert q.shape == (n, 4)
    assert np.allclose((q**2).sum(axis=1), 1.0, rtol=0, atol=1e-12)
    # in free fall, before any sphere touches: the same drop for all, g t^2 / 2 less the
    # non-viscous damping's alpha_t of the force (eq. 25). The scheme's start from v = 0
    # puts the drop 1.1e-3 above that (measured); 2e-3 holds it, while the undamped drop
    # (1 / (1 - alpha): 11 %) fails
    d = sim.case.to_dict()
    g, alpha = d["gravity"][2], d["damping"]["alpha_t"]
    z = sim.positions[np.argsort(sim.ids), 2]
    dz = z - z0
    assert dz.max() - dz.min() <= 100 * np.finfo(float).eps * abs(z).max()  # round-off of z
    assert dz.mean() == pytest.approx(0.5 * (1 - alpha) * g * sim.time**2, rel=2e-3)


def test_progress_callback(tmp_path):
    seen = []
    case = lithos.Case.from_file(EXAMPLES / "block_compression_2d.toml").with_values(
        {"stop": None}
    )
    case.run(tmp_path / "o", progress=seen.append)
    assert seen and all(p["unit"] == "steps" for p in seen)
    steps = [p["step"] for p in seen]
    assert steps == sorted(steps) and all(0 < p["step"] < p["total_steps"] for p in seen)
    with pytest.raises(RuntimeError, match="from the callback"):

        def fail(p):
            raise RuntimeError("from the callback")

        case.run(tmp_path / "p", progress=fail)


# --- checkpoints ---


def test_checkpoint_resumes_with_the_same_bits(tmp_path):
    case = block()
    sim = case.simulation()
    sim.step(300)
    saved = sim.save(tmp_path / "ck")
    assert os.path.exists(saved)
    sim.step(300)
    resumed = lithos.Simulation.resume(case, tmp_path / "ck")
    assert resumed.steps == 300
    resumed.step(300)
    assert state_bits(resumed) == state_bits(sim)
    assert resumed.energy == sim.energy


def test_resume_from_a_cli_checkpoint(tmp_path, cli):
    case = block(**{"output.checkpoint_every_steps": 1000})
    assert cli(write_case(case, tmp_path / "case.toml"), tmp_path / "cli") == 0
    expected = json.loads((tmp_path / "cli" / "summary.json").read_text())
    sim = lithos.Simulation.resume(case, tmp_path / "cli")
    assert 0 < sim.steps < expected["steps"] and sim.steps % 1000 == 0
    sim.step(expected["steps"] - sim.steps)
    assert sim.energy["bond_elastic"] == expected["energy_j"]["bond_elastic"]
    assert sim.energy["work_walls"] == expected["energy_j"]["work_walls"]
    # and the CLI's own resume, from Python
    again = case.run(tmp_path / "cli", resume=True)
    assert again["status"] == "completed"


# --- bad input ---


def test_bad_input_raises_errors_that_name_the_key(tmp_path):
    with pytest.raises(lithos.CaseError) as e:
        lithos.Case.from_dict({"dimension": 2, "bonds": {"kn": -1.0}})
    assert e.value.key == "bonds.kn" and e.value.exit_code == 2
    assert "> 0" in str(e.value)
    with pytest.raises(lithos.CaseError) as e:
        lithos.Case.from_toml("dimension = 2\n[time]\nduration = \"long\"\n")
    assert e.value.key == "time.duration" and e.value.line == 3
    with pytest.raises(lithos.CaseError) as e:
        lithos.Case.from_dict({"dimension": 4})
    assert e.value.key == "dimension" and "allowed are 2 and 3" in str(e.value)
    # a dict's case has no lines of its own, also for errors found when it runs
    with pytest.raises(lithos.CaseError) as e:
        lithos.Case.from_dict(
            {
                "dimension": 2,
                "time": {"duration": 1e-4},
                "contact": {"kn": 1e9},
                "particles": [
                    {"kind": "list", "radius": 1e-3, "density": 2600.0, "positions": [[0, 0]]}
                ],
            }
        ).simulation()
    assert e.value.key == "contact.kt" and e.value.line is None
    with pytest.raises(lithos.CaseError, match="cannot read"):
        lithos.Case.from_file(tmp_path / "missing.toml")
    with pytest.raises(TypeError, match="`contact.kn`"):
        lithos.Case.from_dict({"dimension": 2, "contact": {"kn": object()}})
    with pytest.raises(lithos.CaseError) as e:
        lithos.Case.from_file(EXAMPLES / "ucs_2d.toml").simulation()
    assert e.value.key == "job"
    with pytest.raises(ValueError, match="past its end"):
        block(**{"walls[5].velocity": [0.0, 0.0]})
    # NumPy values go in as numbers
    c = block(**{"bonds.kn": np.float64(3.0e10), "output.snapshots": np.int64(2)})
    assert c.to_dict()["bonds"]["kn"] == 3.0e10
    # an error raised at run time (the time step above the bound) names its key too
    with pytest.raises(lithos.CaseError) as e:
        block(**{"time.time_step_factor": None, "time.time_step": 1.0}).run(tmp_path / "o")
    assert e.value.key == "time.time_step"
    assert not (tmp_path / "o").exists()


def test_notes_are_warnings(tmp_path):
    with pytest.warns(UserWarning, match=r"\[test\] is ignored"):
        block(**{"test.stop_fraction": 0.5}).run(tmp_path / "o")


def test_lab_test_and_calibration_from_python(tmp_path):
    r = lithos.lab_test(EXAMPLES / "ucs_2d.toml", tmp_path / "ucs")
    assert r.summary["job"] == "ucs"
    # the curve is sampled, the peak taken at every step
    peak = r.summary["peak_stress_pa"]
    assert 0.95 * peak < r.curve["stress_pa"].max() <= peak
    assert len(r.curve["strain"]) == len(r.curve["stress_pa"]) > 10
    with pytest.raises(lithos.CaseError, match="laboratory test"):
        lithos.lab_test(EXAMPLES / "bond_pull_2d.toml", tmp_path / "x")
    # the example's sigma_t / UCS target is out of the paper's bond's reach: said as a note
    with pytest.warns(UserWarning, match="out of reach"):
        c = lithos.calibrate(EXAMPLES / "calibrate_2d.toml", tmp_path / "cal")
    assert c.summary["job"] == "calibrate"
    assert len(c.runs) > 0 and len(next(iter(c.runs.values()))) >= 2


def test_ctrl_c_stops_a_run_cleanly(tmp_path):
    case = lithos.Case.from_file(EXAMPLES / "block_compression_2d.toml").with_values(
        {"time.duration": 1.0, "stop": None}
    )
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        case.run(tmp_path / "o")
    timer.join()
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] > 0
