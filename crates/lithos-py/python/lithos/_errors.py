"""The exceptions lithos raises. Each carries ``exit_code``, the code ``lithos run`` exits
with for the same failure (2 bad input, 3 unstable, 1 output, 4 out of reach)."""


class LithosError(Exception):
    """Any failure of a lithos call."""

    exit_code = 1


class CaseError(LithosError, ValueError):
    """A case that cannot run as written: ``key`` names the key (a dotted path such as
    ``bonds.kn`` or ``walls[1].normal``), ``line`` its line in ``file`` where known."""

    exit_code = 2
    key = None
    line = None
    file = None


class UnstableError(LithosError, RuntimeError):
    """The run went unstable; the outputs up to the last good state are kept."""

    exit_code = 3


class OutputError(LithosError, OSError):
    """Outputs cannot be written, or the output folder holds another program's files."""


class CheckpointError(LithosError):
    """A checkpoint cannot be written, read, or does not fit the case."""


class OutOfReachError(LithosError):
    """A calibration target the specimen and the levers cannot reach."""

    exit_code = 4


class FitError(LithosError):
    """A calibration sweep whose tests gave no usable numbers."""

    exit_code = 3
