"""lithos from Python: cases, runs, step-by-step simulations, laboratory tests, sweeps.

    import lithos
    case = lithos.Case.from_file("examples/ucs_2d.toml")
    summary = case.run(out="out/ucs")              # as `lithos run CASE --out out/ucs`
    summaries = lithos.sweep([case.with_values({"bonds.normal_strength": s}) for s in (10e6, 20e6)],
                             ["out/s10", "out/s20"])
    sim = lithos.Case.from_file("examples/block_compression_2d.toml").simulation()
    sim.run(1000, hook=lambda s: s.bonds_broken > 100, every=50)
    sim.positions                                  # NumPy view of the particles' centres (m)

Every quantity is in SI units, 2D ones per unit thickness. See docs/python.md.
"""

import csv as _csv
import os as _os
from typing import Dict, NamedTuple

import numpy as _np

from ._errors import (
    CaseError,
    CheckpointError,
    FitError,
    LithosError,
    OutOfReachError,
    OutputError,
    UnstableError,
)
from ._lithos import Case, Simulation, __version__, sweep

__all__ = [
    "Case",
    "Simulation",
    "sweep",
    "run",
    "lab_test",
    "calibrate",
    "read_table",
    "LabResult",
    "CalibrationResult",
    "LithosError",
    "CaseError",
    "UnstableError",
    "OutputError",
    "CheckpointError",
    "OutOfReachError",
    "FitError",
    "__version__",
]

_LAB_JOBS = ("ucs", "brazilian", "biaxial", "triaxial")


def read_table(path) -> Dict[str, _np.ndarray]:
    """A CSV table that lithos wrote (history.csv, lab_curve.csv, runs.csv, ...) as a dict
    of NumPy arrays, one per column, keyed by the header's names. Numbers are read exactly
    as written (every digit lithos prints); a column that is not numeric stays strings."""
    with open(path, newline="") as f:
        rows = list(_csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    out = {}
    for k, name in enumerate(header):
        col = [r[k] if k < len(r) else "" for r in body]
        try:
            out[name] = _np.array([float(x) for x in col], dtype=float)
        except ValueError:
            out[name] = _np.array(col, dtype=object)
    return out


def _as_case(case) -> Case:
    """A Case as it is, or read from the path of a case file."""
    return case if isinstance(case, Case) else Case.from_file(_os.fspath(case))


def run(case, out, **kwargs) -> dict:
    """Runs a case (a Case, or the path of a case file) as `lithos run CASE --out OUT`;
    returns the summary. Keywords go to `Case.run` (threads, resume, progress)."""
    case = _as_case(case)
    return case.run(out, **kwargs)


class LabResult(NamedTuple):
    """A laboratory test's summary (summary.json) and its curve (lab_curve.csv: strain,
    stress_pa, ... as arrays)."""

    summary: dict
    curve: Dict[str, _np.ndarray]


def lab_test(case, out, **kwargs) -> LabResult:
    """Runs a laboratory test (job = "ucs", "brazilian", "biaxial" or "triaxial")."""
    case = _as_case(case)
    if case.job not in _LAB_JOBS:
        raise CaseError(
            f"`job`: is \"{case.job}\"; a laboratory test is one of {', '.join(_LAB_JOBS)}"
        )
    summary = case.run(out, **kwargs)
    return LabResult(summary, read_table(_os.path.join(_os.fspath(out), "lab_curve.csv")))


class CalibrationResult(NamedTuple):
    """A calibration's summary, the table of its virtual tests (runs.csv) and the fitted
    curves of its levers (curve_<name>.csv), as arrays."""

    summary: dict
    runs: Dict[str, _np.ndarray]
    curves: Dict[str, Dict[str, _np.ndarray]]


def calibrate(case, out, **kwargs) -> CalibrationResult:
    """Runs a calibration (job = "calibrate") as `lithos calibrate`."""
    case = _as_case(case)
    if case.job != "calibrate":
        raise CaseError(f"`job`: is \"{case.job}\"; a calibration is job = \"calibrate\"")
    summary = case.run(out, **kwargs)
    out = _os.fspath(out)
    runs_csv = _os.path.join(out, "runs.csv")
    runs = read_table(runs_csv) if _os.path.exists(runs_csv) else {}
    curves = {
        f[len("curve_") : -len(".csv")]: read_table(_os.path.join(out, f))
        for f in sorted(_os.listdir(out))
        if f.startswith("curve_") and f.endswith(".csv")
    }
    return CalibrationResult(summary, runs, curves)
