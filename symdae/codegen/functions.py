"""The CasADi Functions that are generated as C, one per job of the stepper.

Every function takes the same arguments ``(t, x, y, p, u)`` (:func:`model_arguments`, the
one place that lists them; the C stepper fills them in one place too, ``set_args`` in
sd_stepper.c): ``p`` is the parameter vector in the order of
:attr:`~symdae.model.system.System.parameters` (sorted global names), ``u`` the external
inputs (empty for a closed model) in the order of :attr:`~symdae.model.system.System.u_names`.  Nothing numeric
from the parameters is baked into the C, so the generated sources, and the build hash,
depend on the model's structure only: every parameter set of a system runs on one library.

Names say what they compute (acados habit): for a model ``rotor``

* ``rotor_f(t, x, y, p, u) -> f``: the full right-hand side (the stepper subtracts ``S x``
  block by block, so one build serves every split);
* ``rotor_frows(t, x, y, p, u) -> f[rows]``: the :attr:`~symdae.model.system.Equations.coupled_rows`
  of ``f``, generated when they are at most half of the rows of a model with at least
  :data:`MODAL_MIN` states: a run with a modal block evaluates only them (``N`` is zero on
  the other rows, see sd_modal in sd_stepper.h);
* per output phase ``k`` (see :class:`~symdae.structure.Structure`):
  direct phases ``rotor_out<k>(t, x, y, p) -> y_k``; loop phases
  ``rotor_res<k>(t, x, y, p) -> g_L`` and ``rotor_jac<k>(t, x, y, p) -> (g_L, dg_L/dy_L)``
  (dense).  CasADi prunes each to the expressions it needs, so a direct phase of two
  trivial outputs costs a handful of instructions instead of a full ``g``;
* ``rotor_jacobians(t, x, y, p) -> (f_x, f_y, g_x, g_y)`` (dense): the partial Jacobians
  from which the stepper forms the reduced Jacobian ``J = f_x + f_y dG/dx`` when a split
  follows the solution (:mod:`symdae.splits`).  Only for ``n_x <= TRACK_NX_MAX``: the
  stepper compiles those splits in only up to that size, and the dense ``n_x x n_x``
  output would make the generated C grow as ``n_x^2`` (about 50 MB of C at
  ``n_x = 1000``) for a function that is never called;
* for a loop that is affine in its own outputs, also ``rotor_sol<k>(t, x, y, p) -> y_L``:
  the Newton step ``y_L - (I - dg_L/dy_L)^{-1} (y_L - g_L)``, which is exact for such a
  loop, as one generated expression (CasADi's symbolic solve), when it is cheaper than
  the Jacobian plus the C stepper's dense LU (:func:`lu_cost`): on the rotor (a loop of 5)
  it costs about 40 % of evaluating the Jacobian and factorising it in C, but the
  symbolic solve grows as ``m^3`` with a large constant (a loop of 15: 7000 instructions
  against 500 for the Jacobian and about 2700 for the LU).  The C stepper falls back to
  the Jacobian and LU path when its result is not finite, so a singular ``I - dg/dy`` is
  still detected and reported the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from symdae.structure import Structure
from symdae.model.system import ARGUMENT_NAMES, System


#: ``SD_TRACK_NX_MAX`` of sd_stepper.h: splits that follow the solution are compiled in up to
#: this ``n_x``, so the dense partial Jacobians are generated only up to it.
TRACK_NX_MAX = 64
#: The smallest symmetric block of ``S`` that the compiled stepper advances in its eigenbasis
#: (sd_modal); smaller blocks keep dense coefficient matrices.
MODAL_MIN = 32


@dataclass(frozen=True)
class PhaseFunctions:
    """Generated functions of one output phase."""

    loop: bool
    affine: bool
    indices: tuple[int, ...]
    eval: ca.Function
    jac: ca.Function | None
    solve: ca.Function | None = None


@dataclass(frozen=True)
class ModelFunctions:
    """Everything that is code-generated for one system."""

    f: ca.Function
    jacobians: ca.Function | None
    phases: tuple[PhaseFunctions, ...]
    f_rows: ca.Function | None = None
    rows: tuple[int, ...] = ()

    def all(self) -> tuple[ca.Function, ...]:
        out = [self.f] + ([self.f_rows] if self.f_rows is not None else [])
        out += [self.jacobians] if self.jacobians is not None else []
        for ph in self.phases:
            out.append(ph.eval)
            if ph.jac is not None:
                out.append(ph.jac)
            if ph.solve is not None:
                out.append(ph.solve)
        return tuple(out)


def _smaller(name: str, args: list[ca.SX], outs: list[ca.SX], names_in: list[str], names_out: list[str]) -> ca.Function:
    """The cheaper of the plain and the common-subexpression-eliminated form.

    Outputs are densified: the C stepper reads plain arrays, never compressed columns.
    """
    outs = [ca.densify(o) for o in outs]
    plain = ca.Function(name, args, outs, names_in, names_out)
    cse = ca.Function(name, args, [ca.cse(o) for o in outs], names_in, names_out)
    return cse if cse.n_instructions() < plain.n_instructions() else plain


#: Argument names of every generated model function, in order (see :func:`model_arguments`).
ARGUMENTS = tuple(ARGUMENT_NAMES)


def model_arguments(system: System) -> list[ca.SX]:
    """The symbols of the arguments :data:`ARGUMENTS` of every generated model function."""
    return system.equations.arguments


def lu_cost(m: int) -> float:
    """Floating-point operations of the C stepper's dense LU with one solve for an ``m x m`` loop
    (``2 m^3 / 3`` for the factorisation, ``2 m^2`` for the triangular solves; Golub & Van Loan,
    Matrix Computations, Section 3.2), the yardstick against which a generated exact step is chosen."""
    return 2.0 * m**3 / 3.0 + 2.0 * m**2


def has_row_function(system: System) -> bool:
    """Whether the generated code has ``f_rows`` (the coupled rows of ``f``): for models of at
    least :data:`MODAL_MIN` states whose coupled rows are at most half of all rows."""
    return system.n_x >= MODAL_MIN and 2 * len(system.equations.coupled_rows) <= system.n_x


def model_functions(system: System, structure: Structure) -> ModelFunctions:
    """Build the Functions to generate, with the parameters as the run-time argument ``p``.

    Depends on ``system.equations`` and ``structure`` only, never on parameter values.
    """
    args = model_arguments(system)
    io = list(ARGUMENTS)
    x, y = system.x_sym, system.y_sym
    name = system.name
    f_sym, g = system.f_sym, system.g_sym
    f = _smaller(f"{name}_f", args, [f_sym], io, ["f"])
    rows = system.equations.coupled_rows
    f_rows = None
    if has_row_function(system):
        f_rows = _smaller(f"{name}_frows", args, [f_sym[list(rows)] if rows else ca.SX(0, 1)], io, ["f_rows"])
    jacobians = None
    if system.n_x <= TRACK_NX_MAX:
        jacobians = _smaller(f"{name}_jacobians", args, [ca.jacobian(e, v) for e in (f_sym, g) for v in (x, y)], io,
                             ["f_x", "f_y", "g_x", "g_y"])
    phases = []
    for k, blk in enumerate(structure.blocks):
        idx = list(blk.indices)
        gk = g[idx]
        if blk.loop:
            J = ca.jacobian(gk, y[idx])
            res = _smaller(f"{name}_res{k}", args, [gk], io, ["g"])
            jac = _smaller(f"{name}_jac{k}", args, [gk, J], io, ["g", "jac_g_y"])
            sol = None
            if blk.affine:
                yL = y[idx]
                step = yL - ca.solve(ca.SX.eye(len(idx)) - J, yL - gk)
                sol = _smaller(f"{name}_sol{k}", args, [step], io, ["y_L"])
                if sol.n_instructions() >= jac.n_instructions() + lu_cost(len(idx)):
                    sol = None
            phases.append(PhaseFunctions(True, blk.affine, blk.indices, res, jac, sol))
        else:
            out = _smaller(f"{name}_out{k}", args, [gk], io, ["y_k"])
            phases.append(PhaseFunctions(False, False, blk.indices, out, None))
    return ModelFunctions(f=f, jacobians=jacobians, phases=tuple(phases), f_rows=f_rows, rows=rows if f_rows else ())
