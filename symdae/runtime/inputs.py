"""Driving signals for a model's external inputs, and their table on a run's stage times.

A run evaluates the inputs only at the times where the stepper evaluates ``f`` and ``g``:
the stage times ``t_n + c_i h`` and the step ends ``t_n + h``.  Every signal (an
expression of ``t`` from ``--input NAME=EXPR``, a CSV table from ``--inputs FILE.csv``, a
Python callable or a pair of arrays) is therefore evaluated once, in Python, at exactly
those times (computed with the same floating-point operations as the backends), and the
run gets one :class:`InputTable`.  Both backends look values up in it with the same
linear interpolation (``sd_stepper.c``: ``input_values``; :meth:`InputTable.at`), which
returns the tabulated value unchanged at a knot, so:

* a smooth signal keeps the method's order (it is exact at every stage time);
* nothing is rebuilt: the table is run-time data of the compiled library (``sd_inputs``);
* a CSV signal is linearly interpolated between its own rows and held outside them.

The price is memory: one row per distinct stage time (a few per step) and input.  An
FMU holds its inputs constant over a communication step: a one-row table.

A signal with a kink or a jump between two stage times is sampled there like any other:
the method's order drops to one (a jump) or two (a kink) unless the step grid has a point
at the kink (docs/model-format.md, "Driving inputs in `simulate`").
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from symdae.errors import InputError, ModelError
from symdae.model.buffered import buffered
from symdae.model.expr import Location, parse
from symdae.model.system import System

#: A signal as the Python API accepts it: a constant, a callable of time, or ``(times, values)``.
Signal = float | Callable[[np.ndarray], object] | tuple[Sequence[float], Sequence[float]]
#: Names accepted for the time column of an input CSV file.
TIME_COLUMNS = ("t", "time")


@dataclass(frozen=True)
class InputTable:
    """Input values ``v[k]`` at times ``t[k]`` (non-decreasing), linear in between, held outside.

    Two rows with the same time make a jump: from that time on the later row holds.

    Attributes
    ----------
    names
        Input names, in the order of the model's ``u``.
    t
        Times, shape ``(n,)``, ``n >= 1``.
    v
        Values, shape ``(n, len(names))``.
    """

    names: tuple[str, ...]
    t: np.ndarray
    v: np.ndarray

    def at(self, time: float, piece: float | None = None) -> np.ndarray:
        """The input values at ``time``: the same lookup as ``input_values`` in sd_stepper.c.

        ``piece``: the time whose row interval is used (an adaptive step's middle, so that a
        step ending at a jump sees the values before it); default ``time``.
        """
        n = len(self.t)
        if n == 1:
            return self.v[0].copy()  # one row: held at every time (without the search)
        at = time if piece is None else piece
        k = min(max(int(np.searchsorted(self.t, at, side="right")) - 1, 0), n - 1)
        a = self.v[k]
        if k + 1 >= n or time <= self.t[k]:
            return a.copy()
        s = (time - self.t[k]) / (self.t[k + 1] - self.t[k])
        return a + s * (self.v[k + 1] - a)

    def sample(self, times: np.ndarray) -> np.ndarray:
        """:meth:`at` for each of ``times`` (the same operations, vectorised); shape ``(len(times), len(names))``."""
        tq = np.asarray(times, dtype=float).ravel()
        n = len(self.t)
        k = np.clip(np.searchsorted(self.t, tq, side="right") - 1, 0, n - 1)
        a = self.v[k]
        hold = (k + 1 >= n) | (tq <= self.t[k])
        k1 = np.minimum(k + 1, n - 1)
        # Held times (at or after the last row, at or before a row) may divide 0 by 0: masked below.
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (tq - self.t[k]) / (self.t[k1] - self.t[k])
            out = a + s[:, None] * (self.v[k1] - a)
        out[hold] = a[hold]
        return out

    def sample_before(self, times: np.ndarray) -> np.ndarray:
        """The limits from the left at ``times``: at a row's time the first row there (the value
        before a jump), elsewhere :meth:`sample`."""
        tq = np.asarray(times, dtype=float).ravel()
        k = np.minimum(np.searchsorted(self.t, tq, side="left"), len(self.t) - 1)
        out = self.sample(tq)
        at_row = self.t[k] == tq
        out[at_row] = self.v[k[at_row]]
        return out


@dataclass(frozen=True)
class TableSignal:
    """A signal given by rows ``(t_k, v_k)``: linear between them, held outside, the later row
    holding where two share a time (the semantics of :class:`InputTable`).  Called with an
    array of times like any signal; its rows make an adaptive run's stops."""

    name: str
    table: InputTable

    def __call__(self, times: np.ndarray) -> np.ndarray:
        return self.table.sample(times)[:, 0]

    @property
    def breakpoints(self) -> np.ndarray:
        """The times where the signal may have a kink or a jump (none for a constant)."""
        return np.unique(self.table.t) if len(self.table.t) > 1 else np.zeros(0)


@dataclass(frozen=True)
class SignalInputs:
    """The inputs of an adaptive run driven by signals that are not all tables: evaluated at
    each time the stepper asks for (the compiled stepper calls back, ``sd_inputs.fn``).

    Attributes
    ----------
    names
        Input names, in the order of the model's ``u``.
    signals
        Per input its signal, or None (held at its default).
    defaults
        The inputs' default values.
    """

    names: tuple[str, ...]
    signals: tuple[Callable[[np.ndarray], np.ndarray] | None, ...]
    defaults: np.ndarray

    def at(self, time: float, piece: float | None = None) -> np.ndarray:
        """The input values at ``time`` (``piece``: as :meth:`InputTable.at`, for the table signals).

        Raises
        ------
        InputError
            If a signal gives a value that is not finite there.
        """
        out = self.defaults.copy()
        for k, sig in enumerate(self.signals):
            if isinstance(sig, TableSignal):
                out[k] = sig.table.at(time, piece)[0]
            elif sig is not None:
                out[k] = float(np.asarray(sig(np.array([time])), dtype=float).ravel()[0])
        _check_finite(out, f"input '{self.names[int(np.argmax(~np.isfinite(out)))]}'", np.full(out.shape, time))
        return out


def constant_table(system: System, values: np.ndarray | None = None) -> InputTable:
    """A one-row table: the inputs held at ``values`` (default: their defaults) at all times."""
    v = system.u_defaults if values is None else np.asarray(values, dtype=float)
    return InputTable(system.u_names, np.array([system.t0]), v.reshape(1, system.n_u))


# ----------------------------------------------------------------------------- signals
def _vectorised(fn: Callable[[np.ndarray], object], name: str) -> Callable[[np.ndarray], np.ndarray]:
    """``fn`` as a function of an array of times; a scalar-only callable is called point by point."""

    def evaluate(times: np.ndarray) -> np.ndarray:
        try:
            out = np.asarray(fn(times), dtype=float)
            if out.shape == times.shape:
                return out
            if out.size == 1:
                return np.full(times.shape, float(out.ravel()[0]))
        except (TypeError, ValueError):
            pass
        try:
            return np.array([float(np.asarray(fn(float(tq)), dtype=float).reshape(())) for tq in times])
        except (TypeError, ValueError) as exc:
            raise InputError(f"input '{name}': the callable must return one number per time ({exc})") from None

    return evaluate


def table_signal(name: str, times: Sequence[float], values: Sequence[float], where: str) -> Callable[[np.ndarray], np.ndarray]:
    """A signal given by samples: linear interpolation, hold outside, as :class:`InputTable`."""
    t = np.asarray(times, dtype=float).ravel()
    v = np.asarray(values, dtype=float).ravel()
    if t.size == 0 or t.shape != v.shape:
        raise InputError(f"{where}: input '{name}' needs as many values as times and at least one ({t.size} times, {v.size} values)")
    _check_finite(t, f"{where}: time of input '{name}'", t)
    _check_finite(v, f"{where}: input '{name}'", t)
    bad = np.flatnonzero(np.diff(t) < 0)
    if bad.size:
        raise InputError(f"{where}: the times of input '{name}' are not non-decreasing: t = {float(t[bad[0]])!r} is "
                         f"followed by t = {float(t[bad[0] + 1])!r}; sort the rows by time")
    return TableSignal(name, InputTable((name,), t, v.reshape(-1, 1)))


def expression_signal(name: str, text: str, system: System, where: str = "--input") -> Callable[[np.ndarray], np.ndarray]:
    """``--input NAME=EXPR``: an expression of ``t`` (and the model's parameters) in the safe expression language."""
    t = ca.SX.sym("t")
    symbols = {"t": t, **{p: ca.SX(v) for p, v in system.parameters.items() if "." not in p}}
    try:
        expr = parse(text, symbols, Location(where, None, name))
    except ModelError as exc:
        raise InputError(str(exc)) from None
    if expr.numel() != 1:
        raise InputError(f"{where} {name}: the expression must be a scalar, got {expr.size1()}x{expr.size2()}")
    fn = ca.Function(f"input_{name}", [t], [expr])

    def evaluate(times: np.ndarray) -> np.ndarray:
        if len(times) == 1:  # an adaptive run asks for one time at a time
            return buffered(fn)(times[0]).ravel()
        return np.array(fn.map(len(times))(times.reshape(1, -1)), dtype=float).ravel() if len(times) else np.zeros(0)

    return evaluate


def parse_input_options(items: Sequence[str], system: System) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """The ``--input NAME=EXPR`` options of the CLI as signals."""
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name or not text.strip():
            raise InputError(f"--input expects NAME=EXPR (an expression of t), got '{item}'")
        if name in out:
            raise InputError(f"--input {name}: given twice")
        _known(name, system, "--input")
        out[name] = expression_signal(name, text, system)
    return out


def read_inputs_csv(path: str | Path, system: System) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """``--inputs FILE.csv``: a time column (``t`` or ``time``) and one column per input.

    Raises
    ------
    InputError
        Missing file, no time column, unknown or repeated columns, a value that is not a
        number or not finite (NaN), time not non-decreasing; the message names the file,
        the column and the row.
    """
    p = Path(path)
    where = f"--inputs {path}"
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except OSError as exc:
        raise InputError(f"{where}: cannot read the file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InputError(f"{where}: not UTF-8 text") from None
    if len(rows) < 2:
        raise InputError(f"{where}: expected a header line and at least one row of values")
    header = [h.strip() for h in rows[0]]
    if header[0] not in TIME_COLUMNS:
        raise InputError(f"{where}: the first column must be the time ('t' or 'time'), got '{header[0]}'")
    names = header[1:]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"{where}: column '{dup[0]}' appears twice")
    for n in names:
        _known(n, system, where, column=True)
    if not names:
        raise InputError(f"{where}: no input columns; the model's inputs are {', '.join(system.u_names) or 'none'}")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"{where}, line {i}: {len(row)} values, the header has {len(header)} columns")
        for j, cell in enumerate(row):
            try:
                data[i - 2, j] = float(cell)
            except ValueError:
                raise InputError(f"{where}, line {i}, column '{header[j]}': '{cell.strip()}' is not a number") from None
            if not math.isfinite(data[i - 2, j]):
                raise InputError(f"{where}, line {i}, column '{header[j]}': value {cell.strip()} is not finite")
    return {n: table_signal(n, data[:, 0], data[:, j + 1], where) for j, n in enumerate(names)}


def require_all(system: System, drive: Mapping[str, object], where: str) -> None:
    """Every external input must be driven (a CSV file of inputs must not miss a column).

    Raises
    ------
    InputError
        Naming the missing inputs.
    """
    missing = [n for n in system.u_names if n not in drive]
    if missing:
        raise InputError(f"{where}: no column for input(s) {', '.join(missing)} of {system.name}; add the column(s) "
                         "(or drive them with --input NAME=EXPR)")


def signals(system: System, inputs: Mapping[str, Signal] | None) -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """Normalise the Python API's ``inputs=`` (name -> constant, callable or ``(times, values)``)."""
    out = {}
    for name, sig in (inputs or {}).items():
        _known(name, system, "inputs")
        if isinstance(sig, TableSignal):
            out[name] = sig
        elif callable(sig):
            out[name] = _vectorised(sig, name)
        elif isinstance(sig, tuple) and len(sig) == 2:
            out[name] = table_signal(name, sig[0], sig[1], "inputs")
        elif isinstance(sig, int | float) and not isinstance(sig, bool) and math.isfinite(float(sig)):
            out[name] = TableSignal(name, InputTable((name,), np.zeros(1), np.full((1, 1), float(sig))))
        else:
            raise InputError(f"inputs['{name}']: expected a finite number, a callable of t or a (times, values) pair, "
                             f"got {type(sig).__name__}")
    return out


def tabulate(system: System, drive: Mapping[str, Callable[[np.ndarray], np.ndarray]], times: np.ndarray) -> InputTable:
    """Evaluate every input at ``times`` (sorted, unique); undriven inputs hold their defaults.

    Raises
    ------
    InputError
        If a signal gives a value that is not finite (naming the input and the time).
    """
    if not drive:
        return constant_table(system)
    v = np.tile(system.u_defaults, (len(times), 1))
    for k, name in enumerate(system.u_names):
        if name in drive:
            col = np.asarray(drive[name](times), dtype=float)
            if col.shape != times.shape:
                raise InputError(f"input '{name}': expected {len(times)} values, got shape {col.shape}")
            _check_finite(col, f"input '{name}'", times)
            v[:, k] = col
    return InputTable(system.u_names, times, v)


def adaptive_inputs(system: System, drive: Mapping[str, Callable[[np.ndarray], np.ndarray]], t0: float,
                    t_end: float) -> tuple[InputTable | SignalInputs, np.ndarray | None]:
    """The inputs of an adaptive run and its stops (the table signals' rows inside ``(t0, t_end)``,
    where a step must end; None if there are none).

    Where every signal is a table (CSV columns, ``(times, values)`` pairs, constants) the
    inputs are one :class:`InputTable` over the union of their rows, exact at any time (each
    signal is linear between its own rows, so between the union's too); where a signal jumps,
    the merged table has two rows at that time.  Otherwise they are :class:`SignalInputs`,
    evaluated at every time the stepper needs (a Python call per evaluation).
    """
    if not drive:
        return constant_table(system), None
    tables = {n: s for n, s in drive.items() if isinstance(s, TableSignal)}
    knots = np.unique(np.concatenate([s.breakpoints for s in tables.values()] + [np.zeros(0)]))
    stops = knots[(knots > t0) & (knots < t_end)]
    if len(tables) < len(drive):
        sigs = tuple(drive.get(n) for n in system.u_names)
        return SignalInputs(system.u_names, sigs, system.u_defaults.copy()), stops if stops.size else None
    times = np.unique(np.concatenate([s.table.t for s in tables.values()]))
    before, after = np.tile(system.u_defaults, (len(times), 1)), np.tile(system.u_defaults, (len(times), 1))
    for k, name in enumerate(system.u_names):
        if name in tables:
            before[:, k] = tables[name].table.sample_before(times)[:, 0]
            after[:, k] = tables[name].table.sample(times)[:, 0]
    jump = np.any(before != after, axis=1)
    rows = np.repeat(np.arange(len(times)), 1 + jump)
    first = np.ones(len(rows), dtype=bool)
    first[1:] = rows[1:] != rows[:-1]
    v = np.where((first & jump[rows])[:, None], before[rows], after[rows])
    return InputTable(system.u_names, times[rows], v), stops if stops.size else None


def _known(name: str, system: System, where: str, column: bool = False) -> None:
    if name not in system.u_names:
        what = "column" if column else "input"
        known = ", ".join(system.u_names) or "none (the model declares no [inputs])"
        raise InputError(f"{where}: unknown {what} '{name}'; the inputs of {system.name} ({system.source}) are: {known}")


def _check_finite(values: np.ndarray, what: str, times: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = bad[0]
        raise InputError(f"{what} is not finite ({values[k]}) at t = {times[k]:.12g}")

