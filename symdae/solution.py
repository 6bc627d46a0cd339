"""Simulation results: the time grid, x and y on it, by global name, and run statistics."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from symdae.errors import OptionalDependencyError, UnknownVariableError
from symdae.fileio import atomic_output, check_output_file
from symdae.methods.registry import method_label

if TYPE_CHECKING:
    import pandas
    import xarray

#: File types :meth:`Solution.save` writes.
SAVE_SUFFIXES = (".csv", ".npz")


@dataclass(frozen=True)
class Stats:
    """Work counters and the error estimate of one run.

    ``wall_s`` is the integration's own wall time (set-up such as coefficient
    computation and code generation excluded; see ``setup_s``).  ``steps`` are the
    accepted steps; ``rejected_steps``, ``h_min`` and ``h_max_used`` describe the steps
    actually taken.  ``error_estimate`` is the global error indicator: for each state the
    sum over all steps of the magnitude of the local error estimate (the method's embedded
    solution, :attr:`~symdae.methods.tableau.Method.embedded`), in the state's own units;
    ``local_error_max`` the largest local estimate.  ``error_estimate_order`` is the power
    of ``h`` in the local estimate (one more than the method's order when the embedded
    solution is of higher order, the method's order when it is lower: then the indicator
    over-estimates the error of the propagated solution, increasingly so for small steps).
    """

    steps: int
    stages: int
    newton_iterations: int
    jacobian_evaluations: int
    f_evaluations: int
    g_evaluations: int
    wall_s: float
    setup_s: float = 0.0
    rejected_steps: int = 0
    h_min: float = 0.0
    h_max_used: float = 0.0
    error_estimate: Mapping[str, float] = field(default_factory=dict)
    local_error_max: Mapping[str, float] = field(default_factory=dict)
    error_estimate_order: int = 0


@dataclass(frozen=True)
class Solution:
    """A trajectory on a fixed time grid.

    Attributes
    ----------
    t
        Grid, shape ``(N+1,)``.
    x, y
        States ``(N+1, n_x)`` and outputs ``(N+1, n_y)`` on the grid.
    x_names, y_names
        Global names of the columns.
    stats
        Work counters.
    method
        The method as the user asked for it (``heerk4``).
    step, split, backend
        How it was computed (``step``: the fixed step, or the first step of an adaptive run).
    parameters
        Parameter values of the model.
    tableau
        The canonical name of the method's tableau (``hochost4``); empty when unknown.
    split_reason
        How the split was found (for the default split: the analysis's reason for its choice).
    predicted_error
        For the analysis's split, the error it predicted for the method and step (relative
        RMS over its trial window, :mod:`symdae.analysis.trial`); else None.
    tolerance
        ``{"rtol": ..., "atol": ...}`` of an adaptive run, ``None`` for fixed steps.
    step_t, step_h
        End time and size of every accepted step of an adaptive run (``None`` for fixed steps).
    x_absmax
        The largest ``|x|`` per state on the grid, as the backend kept it while storing the rows
        (``None``: computed from ``x`` where needed).

    ``sol[name]`` is the column of a state or output by global name (or ``t``); an
    unknown name raises :class:`~symdae.errors.UnknownVariableError`, a ``KeyError``.
    ``name in sol`` tells whether ``sol[name]`` exists.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    x_names: tuple[str, ...]
    y_names: tuple[str, ...]
    stats: Stats
    method: str
    step: float
    split: str
    backend: str
    parameters: Mapping[str, float] = field(default_factory=dict)
    tableau: str = ""
    split_reason: str = ""
    predicted_error: float | None = None
    tolerance: Mapping[str, object] | None = None
    step_t: np.ndarray | None = None
    step_h: np.ndarray | None = None
    x_absmax: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def adaptive(self) -> bool:
        """True for a run whose steps the error control chose."""
        return self.tolerance is not None

    def relative_error_estimate(self) -> dict[str, float]:
        """``error_estimate`` of each state divided by the state's largest magnitude on the grid
        (0 where the state is identically zero and its estimate too)."""
        if self.x_absmax is not None:
            scales = self.x_absmax
        else:
            scales = np.abs(self.x).max(axis=0, initial=0.0) if self.x.size else np.zeros(len(self.x_names))
        out = {}
        for name, scale in zip(self.x_names, scales.tolist(), strict=True):
            est = float(self.stats.error_estimate.get(name, 0.0))
            out[name] = est / scale if scale > 0 else (0.0 if est == 0 else float("inf"))
        return out

    @property
    def names(self) -> tuple[str, ...]:
        """Every column name: ``t``, then the states, then the outputs."""
        return ("t", *self.x_names, *self.y_names)

    @property
    def method_label(self) -> str:
        """``heerk4 (hochost4)``: the requested method with its tableau when they differ."""
        return method_label(self.method, self.tableau)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self.names

    def __getitem__(self, name: str) -> np.ndarray:
        """Column of a state or output by global name (``sol['blades.phi1']``).

        Raises
        ------
        UnknownVariableError
            (a ``KeyError``) naming the close matches and all names.
        """
        if name == "t":
            return self.t
        if name in self.x_names:
            return self.x[:, self.x_names.index(name)]
        if name in self.y_names:
            return self.y[:, self.y_names.index(name)]
        raise UnknownVariableError(str(name), self.names)

    @property
    def final_x(self) -> dict[str, float]:
        return dict(zip(self.x_names, self.x[-1].tolist(), strict=True))

    def _attrs(self) -> dict[str, object]:
        """How the solution was computed, for the ``attrs`` of pandas/xarray objects."""
        out: dict[str, object] = {"method": self.method, "tableau": self.tableau, "step": self.step, "split": self.split,
                                  "backend": self.backend, "parameters": dict(self.parameters)}
        if self.tolerance is not None:
            out.update({f"tolerance {k}": v for k, v in self.tolerance.items()})
        return out

    def summary(self) -> dict[str, object]:
        """JSON-ready summary (``symdae simulate --json``)."""
        return {
            "method": self.method,
            "tableau": self.tableau,
            "step": self.step,
            "split": self.split,
            "split_reason": self.split_reason,
            "predicted_error": self.predicted_error,
            "backend": self.backend,
            "t0": float(self.t[0]),
            "t_end": float(self.t[-1]),
            "parameters": dict(self.parameters),
            "tolerance": None if self.tolerance is None else dict(self.tolerance),
            **asdict(self.stats),
            "error_estimate_relative": self.relative_error_estimate(),
            "final_x": self.final_x,
        }

    def _columns(self, variables: Sequence[str] | None) -> list[str]:
        """The state and output names to export: ``variables`` (checked; ``t`` dropped) or all."""
        if variables is None:
            return [*self.x_names, *self.y_names]
        for v in variables:
            if v not in self:
                raise UnknownVariableError(v, self.names)
        return [v for v in variables if v != "t"]

    def save(self, path: str | Path, variables: Sequence[str] | None = None) -> Path:
        """Write CSV (header ``t,<names>``) or NPZ (``names``, ``data``, ``summary``), atomically.

        Parameters
        ----------
        path
            Ends in ``.csv`` or ``.npz``; its folder must exist.
        variables
            The states and outputs to write, in this order (default: all states, then all
            outputs); ``t`` is always the first column.

        The file is written under a temporary name in the same folder and renamed, so a
        failed or interrupted run never leaves a partial file under the requested name;
        it gets the permissions of any new file under the umask.

        Raises
        ------
        OutputError
            Unknown suffix, missing or unwritable folder.
        UnknownVariableError
            A name in ``variables`` is not a state or output.
        """
        p = check_output_file(path, "output file", SAVE_SUFFIXES)
        names = ["t", *self._columns(variables)]
        cols = np.column_stack([self[n] for n in names])
        with atomic_output(p) as tmp, open(tmp, "wb") as fh:
            if p.suffix.lower() == ".csv":
                np.savetxt(fh, cols, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
            else:
                np.savez(fh, names=np.array(names), data=cols, summary=json.dumps(self.summary()))
        return p

    def to_pandas(self, variables: Sequence[str] | None = None) -> pandas.DataFrame:
        """The trajectory as a ``pandas.DataFrame`` (needs the ``pandas`` extra).

        Columns are the global names (``variables``, default all states then outputs), the
        index is ``t``; ``df.attrs`` holds method, tableau, step, split, backend and
        parameters.

        Raises
        ------
        OptionalDependencyError
            pandas is not installed.
        """
        try:
            import pandas as pd
        except ImportError:
            raise OptionalDependencyError("Solution.to_pandas needs pandas: pip install 'symdae[pandas]'") from None
        names = self._columns(variables)
        df = pd.DataFrame({n: self[n] for n in names}, index=pd.Index(self.t, name="t"))
        df.attrs.update(self._attrs())
        return df

    def to_xarray(self, variables: Sequence[str] | None = None) -> xarray.Dataset:
        """The trajectory as an ``xarray.Dataset`` (needs the ``xarray`` extra).

        One data variable per global name (``variables``, default all states then outputs)
        on the coordinate ``t``; ``ds.attrs`` holds method, tableau, step, split and backend
        and one ``parameter <name>`` entry per parameter (flat, so ``to_netcdf`` works).

        Raises
        ------
        OptionalDependencyError
            xarray is not installed.
        """
        try:
            import xarray as xr
        except ImportError:
            raise OptionalDependencyError("Solution.to_xarray needs xarray: pip install 'symdae[xarray]'") from None
        attrs = self._attrs()
        parameters = attrs.pop("parameters")
        attrs.update({f"parameter {k}": v for k, v in parameters.items()})
        names = self._columns(variables)
        return xr.Dataset({n: ("t", self[n]) for n in names}, coords={"t": self.t}, attrs=attrs)
