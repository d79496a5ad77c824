"""The exceptions tofly raises. Catch :class:`ToflyError` to catch them all."""

from __future__ import annotations

__all__ = [
    "ToflyError",
    "InvalidInputError",
    "InfeasibleError",
    "SolverError",
    "PrecisionError",
    "OutputError",
    "PlotUnavailableError",
]


class ToflyError(Exception):
    """Base class of every error raised by tofly."""


class InvalidInputError(ToflyError, ValueError):
    """An argument is malformed: NaN or inf, a wrong shape, a non-positive limit, a broken polygon."""


class InfeasibleError(ToflyError):
    """The inputs are valid, but no trajectory exists (for example ``accel_max <= |g|`` and a goal above)."""


class SolverError(ToflyError):
    """A numerical method failed to converge or its result failed verification.

    tofly never returns an unverified trajectory; it raises this instead.
    """


class PrecisionError(SolverError):
    """The problem is too ill-conditioned to solve in float64.

    Raised when a result misses its verification tolerance by as much as rounding of the
    problem's own terms can cause: near hover (``accel_max`` within a few parts per million of
    ``|g|``) a move takes so long that the end state is a difference of numbers many orders of
    magnitude larger than the move. The message gives the thrust margin and the threshold.
    """


class OutputError(ToflyError, OSError):
    """A file or directory could not be written: no such directory, no permission, a full disk.

    Also an :class:`OSError` with the operating system's ``errno``, and it names the user's path,
    never a temporary file. Nothing partial is left behind.
    """


class PlotUnavailableError(ToflyError):
    """matplotlib, which the figures need, is not installed (``pip install 'tofly[plot]'``).

    ``tofly demo``, ``survey`` and ``report`` raise it before any work, so that nothing is written.
    """
