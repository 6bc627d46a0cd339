"""Size limits of a run, checked before any work (``force=True`` / ``--force`` lifts them).

A mistyped ``--until 1e9`` would otherwise start 1e12 steps or try to allocate terabytes for
the stored grid.  Both backends store ``t`` and every state and output at each stored grid
point as float64.
"""

from __future__ import annotations

from symdae.errors import LimitError, force_hint, option

#: Most steps a run may take without ``force``.
MAX_STEPS = 10**9
#: Most bytes of stored output (``t``, ``x`` and ``y`` on the stored grid) without ``force``.
MAX_STORED_BYTES = 2 * 1024**3
#: Default attempted-step limit of an adaptive run.
DEFAULT_MAX_STEPS = 10_000_000


def stored_rows(n_steps: int, every: int) -> int:
    """Stored grid points: every ``every``-th step from 0, and the last one."""
    return n_steps // every + 1 + (1 if n_steps % every else 0)


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units (``1.5 GiB``)."""
    units = ("B", "KiB", "MiB", "GiB", "TiB", "PiB")
    k = 0
    while n >= 1024 and k < len(units) - 1:
        n, k = n / 1024, k + 1
    return f"{n:.3g} {units[k]}"


def check_run_size(n_steps: int, every: int, n_x: int, n_y: int, force: bool = False) -> None:
    """Refuse a run above :data:`MAX_STEPS` steps or :data:`MAX_STORED_BYTES` of stored output.

    Parameters
    ----------
    n_steps
        Steps of the run.
    every
        Store every ``every``-th grid point (and the last).
    n_x, n_y
        Numbers of states and outputs.
    force
        Skip the check.

    Raises
    ------
    LimitError
        Naming the size, the limit and the options that change it.
    """
    if force:
        return
    if n_steps > MAX_STEPS:
        raise LimitError(f"run of {n_steps:.3g} steps exceeds the limit of {MAX_STEPS:.0e} steps: "
                         f"use a larger {option('step')} or an earlier {option('until')}, {force_hint()}")
    rows = stored_rows(n_steps, every)
    size = rows * (n_x + n_y + 1) * 8
    if size > MAX_STORED_BYTES:
        raise LimitError(f"stored output of {format_bytes(size)} ({rows:.3g} points x {n_x + n_y + 1} columns) exceeds the "
                         f"limit of {format_bytes(MAX_STORED_BYTES)}: store fewer points with a larger {option('every')} "
                         f"(now {every}), a larger {option('step')} or an earlier {option('until')}, {force_hint()}")


def check_input_table(n_rows: int, n_u: int, force: bool = False) -> None:
    """Refuse a driving-input table (one row per stage time, :mod:`symdae.runtime.inputs`)
    above :data:`MAX_STORED_BYTES`.

    Raises
    ------
    LimitError
        Naming the size, the limit and the options that change it.
    """
    size = n_rows * (n_u + 1) * 8
    if not force and size > MAX_STORED_BYTES:
        raise LimitError(f"the table of driven inputs at the stage times needs {format_bytes(size)} ({n_rows:.3g} times x "
                         f"{n_u + 1} columns), above the limit of {format_bytes(MAX_STORED_BYTES)}: use a larger "
                         f"{option('step')} or an earlier {option('until')}, {force_hint()}")


#: Rows and accepted steps one ``sd_evolve`` call stores before it returns ``SD_MORE`` (the
#: compiled backend's chunk; with dense output it also bounds the grid times one step may span,
#: which the reference backend follows so that both take the same steps).
CHUNK_ROWS = 4096
