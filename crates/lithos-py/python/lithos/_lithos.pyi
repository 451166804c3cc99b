"""Type hints of the compiled part of lithos (see docs/python.md)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Literal, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike]
F64 = npt.NDArray[np.float64]

__version__: str

class Case:
    """A case file's text, checked when made with the errors of `lithos run`."""

    @staticmethod
    def from_file(path: _Path) -> "Case": ...
    @staticmethod
    def from_toml(text: str, base_dir: Optional[_Path] = None) -> "Case": ...
    @staticmethod
    def from_dict(d: Mapping[str, Any], base_dir: Optional[_Path] = None) -> "Case": ...
    def to_dict(self) -> Dict[str, Any]: ...
    def with_values(self, values: Mapping[str, Any]) -> "Case":
        """A copy with values changed by dotted keys ("bonds.kn", "walls[1].velocity");
        None removes a key."""
    @property
    def toml(self) -> str: ...
    @property
    def job(self) -> str: ...
    @property
    def dimension(self) -> int: ...
    @property
    def base_dir(self) -> str: ...
    def run(
        self,
        out: _Path,
        threads: Optional[int] = None,
        resume: bool = False,
        progress: Optional[Callable[[Dict[str, Any]], None]] = None,
    ) -> Dict[str, Any]:
        """`lithos run CASE --out OUT`: the same outputs; returns summary.json as a dict."""
    def simulation(self, threads: Optional[int] = None) -> "Simulation": ...

class Simulation:
    """The world of a job = "simulation" case, stepped by the script. Array properties
    marked "view" share the world's memory (read-only) and show every later step."""

    def __init__(self, case: Case, threads: Optional[int] = None) -> None: ...
    @staticmethod
    def resume(case: Case, path: _Path, threads: Optional[int] = None) -> "Simulation": ...
    def save(self, path: _Path) -> str: ...
    def snapshot(self, out: _Path) -> None:
        """VTU frames (and PVD series), a history.csv row, bond_breaks.csv, energy.png."""
    def step(self, n: int = 1) -> None: ...
    def run(
        self,
        steps: int,
        hook: Optional[Callable[["Simulation"], Any]] = None,
        every: int = 1,
    ) -> Literal["completed", "stopped"]: ...
    def set_wall_velocity(self, name: str, velocity: Sequence[float]) -> None: ...
    def set_prescribed_velocity(
        self,
        ids: Sequence[int],
        velocity: Sequence[float],
        angular_velocity: Optional[Sequence[float]] = None,
    ) -> None: ...
    def __len__(self) -> int: ...
    @property
    def steps(self) -> int: ...
    @property
    def time(self) -> float:
        """t^n, s."""
    @property
    def dt(self) -> float: ...
    @property
    def critical_time_step(self) -> float: ...
    @property
    def dimension(self) -> int: ...
    @property
    def case(self) -> Case: ...
    @property
    def ids(self) -> npt.NDArray[np.uint64]:
        """View (n,): each slot's particle id."""
    @property
    def positions(self) -> F64:
        """View (n, dim), m."""
    @property
    def reference_positions(self) -> F64:
        """View (n, dim), m."""
    @property
    def velocities(self) -> F64:
        """View (n, dim), m/s, at the half step."""
    @property
    def angular_velocities(self) -> F64:
        """View (n,) in 2D, (n, 3) in 3D, rad/s, at the half step."""
    @property
    def forces(self) -> F64:
        """View (n, dim), N: the resultant contact forces."""
    @property
    def torques(self) -> F64:
        """View (n,) in 2D, (n, 3) in 3D, N m."""
    @property
    def radii(self) -> F64:
        """View (n,), m."""
    @property
    def masses(self) -> F64:
        """View (n,), kg."""
    @property
    def orientations(self) -> F64:
        """Copy: angles (n,) in 2D, quaternions (x, y, z, w) (n, 4) in 3D."""
    @property
    def stresses(self) -> F64:
        """Copy (n, 3, 3), Pa: each particle's stress, eq. (50)."""
    @property
    def bonds(self) -> Dict[str, npt.NDArray[Any]]:
        """Copies: i, j (ids), intact, normal_force, tangential_force (N)."""
    @property
    def bonds_broken(self) -> int: ...
    @property
    def energy(self) -> Dict[str, float]:
        """The ledger, J, with summary.json's energy_j keys and balance_error."""
    @property
    def walls(self) -> List[Dict[str, Any]]: ...
    @property
    def tools(self) -> List[Dict[str, Any]]: ...
    @property
    def fe_nodes(self) -> Optional[F64]:
        """Copy (nodes, dim), m; None without elements."""
    @property
    def fe_connectivity(self) -> Optional[npt.NDArray[np.uint32]]: ...
    @property
    def fe_displacements(self) -> Optional[F64]:
        """View (nodes, dim), m."""
    @property
    def fe_velocities(self) -> Optional[F64]:
        """View (nodes, dim), m/s, at the half step."""
    @property
    def fe_stresses(self) -> Optional[F64]:
        """Copy (elements, 6), Pa: xx, yy, zz, xy, yz, xz."""

def sweep(
    cases: Sequence[Case], outs: Sequence[_Path], workers: Optional[int] = None
) -> List[Dict[str, Any]]:
    """Runs the cases at once, each into its own folder; their summaries in order."""
