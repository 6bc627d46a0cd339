"""Coupled systems: submodels plus connections give the global index-1 DAE.

Coupling replaces every input ``u_i`` by the output it is connected to, which yields the
global system of thesis (?)/(1.1.5)::

    x' = f(t, x, y)          (full right-hand side; a split later writes it S x + fbar)
    y  = g(t, x, y)

Orderings (documented because every array in symdae follows them):

* ``x`` is the concatenation of the submodels' states, submodels in declaration order,
  states in declaration order within a submodel;
* ``y`` is the concatenation of the submodels' outputs in the same way;
* ``p`` holds the parameters sorted by global name.

Parameters stay symbolic in :attr:`System.f_sym`/:attr:`System.g_sym` (the analysis
differentiates with respect to them); the numeric CasADi Functions ``f``, ``g`` and
``jac_g_y`` have the current parameter values substituted.

Everything that does not depend on the parameter values (symbols, the coupled
equations, the CasADi Functions of ``(t, x, y, p)``, ``x0(p)`` and the declared
``S(p)``) lives in one :class:`Equations` value that :meth:`System.with_parameters`
shares between all variants of a system, so a new parameter set costs evaluations,
never symbolic work (issue 13).  Code generation (:mod:`symdae.codegen`) and the output
structure (:func:`symdae.structure.structure_of`) are keyed by it too.
"""

from __future__ import annotations

import difflib
import logging
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sp

from symdae.errors import CouplingError, ModelError, ParameterError
from symdae.model.buffered import buffered
from symdae.model.interface import DeclaredOutput, ExternalInput
from symdae.model.submodel import Submodel, check_name, check_value

log = logging.getLogger(__name__)

#: The arguments of every numeric and generated model function: time, states, outputs,
#: parameters, external inputs.
ARGUMENT_NAMES = ["t", "x", "y", "p", "u"]


@dataclass(frozen=True)
class DrivenFunctions:
    """CasADi Functions of ``(t, x, y, u)`` (parameters substituted): what a run with driven inputs evaluates."""

    f: ca.Function
    g: ca.Function
    jac_g_y: ca.Function


@dataclass(frozen=True, eq=False)
class Equations:
    """The parameter-independent part of a coupled system (immutable, compared by identity).

    Symbols, the coupled equations and the CasADi Functions with the parameter vector
    ``p`` as an argument (ordered like :attr:`System.parameters`: sorted global names).
    :meth:`System.with_parameters` shares one ``Equations`` between all variants of a
    system, so their symbolic work (coupling, Jacobians, Function construction) is done
    once; it also keys the caches of the output structure and of the generated code.

    Attributes
    ----------
    submodels
        The submodels, in order.
    connections
        Global input name -> global output name or external input name.
    param_syms
        Global parameter name -> symbol, sorted by name.
    input_names
        The external inputs, in the order of ``u``.
    """

    submodels: tuple[Submodel, ...]
    connections: Mapping[str, str]
    param_syms: Mapping[str, ca.SX]
    input_names: tuple[str, ...] = ()

    @cached_property
    def x_names(self) -> tuple[str, ...]:
        return tuple(s.global_name(v) for s in self.submodels for v in s.states)

    @cached_property
    def y_names(self) -> tuple[str, ...]:
        return tuple(s.global_name(v) for s in self.submodels for v in s.outputs)

    @cached_property
    def y_index(self) -> Mapping[str, int]:
        return {n: i for i, n in enumerate(self.y_names)}

    @cached_property
    def t_sym(self) -> ca.SX:
        return self.submodels[0].t

    @cached_property
    def x_sym(self) -> ca.SX:
        return ca.vertcat(*[s.x for s in self.submodels])

    @cached_property
    def y_sym(self) -> ca.SX:
        return ca.SX.sym("y", len(self.y_names))

    @cached_property
    def p_sym(self) -> ca.SX:
        return ca.vertcat(*self.param_syms.values()) if self.param_syms else ca.SX(0, 1)

    @cached_property
    def u_sym(self) -> ca.SX:
        """The external inputs' symbols (column, possibly empty)."""
        return ca.vertcat(*[ca.SX.sym(n) for n in self.input_names]) if self.input_names else ca.SX(0, 1)

    @cached_property
    def coupled(self) -> tuple[ca.SX, ca.SX]:
        """``(f, g)`` with every input replaced by the output or the external input it is connected to."""
        u_index = {n: k for k, n in enumerate(self.input_names)}

        def source(inp: str) -> ca.SX:
            src = self.connections[inp]
            return self.u_sym[u_index[src]] if src in u_index else self.y_sym[self.y_index[src]]

        u_all = ca.vertcat(*[s.u for s in self.submodels])
        y_of_u = ca.vertcat(*[source(s.global_name(u)) for s in self.submodels for u in s.inputs])
        f = ca.vertcat(*[s.f for s in self.submodels])
        g = ca.vertcat(*[s.g for s in self.submodels])
        if u_all.numel():
            f, g = ca.substitute([f, g], [u_all], [y_of_u])
        return f, g

    @cached_property
    def S_sym(self) -> ca.SX:
        """Block-diagonal declared stiff part in the parameters (structural zeros where none)."""
        return ca.diagcat(*[ca.SX(sub.n_x, sub.n_x) if sub.S is None else sub.S for sub in self.submodels])

    @cached_property
    def x0_sym(self) -> ca.SX:
        """The initial states in the parameters."""
        return ca.vertcat(*[s.x0 for s in self.submodels]) if self.x_sym.numel() else ca.SX(0, 1)

    @cached_property
    def x0_fn(self) -> ca.Function:
        """``x0(p)``: the initial states."""
        return ca.Function("x0", [self.p_sym], [self.x0_sym])

    @cached_property
    def S_fn(self) -> ca.Function:
        """``S(p)``: the declared stiff part (sparse: its structural nonzeros only, so that a model
        with tens of thousands of states does not build an n_x x n_x symbolic matrix)."""
        return ca.Function("S_declared", [self.p_sym], [self.S_sym])

    @cached_property
    def f_fn(self) -> ca.Function:
        """``f(t, x, y, p, u)``."""
        return ca.Function("f", self.arguments, [self.coupled[0]], ARGUMENT_NAMES, ["f"])

    @cached_property
    def g_fn(self) -> ca.Function:
        """``g(t, x, y, p, u)``."""
        return ca.Function("g", self.arguments, [self.coupled[1]], ARGUMENT_NAMES, ["g"])

    @cached_property
    def jac_g_y_sym(self) -> ca.SX:
        """Exact ``dg/dy (t, x, y, p, u)`` as sparse SX (its sparsity is the output graph)."""
        return ca.jacobian(self.coupled[1], self.y_sym)

    @cached_property
    def jac_g_y_fn(self) -> ca.Function:
        """Exact dense ``dg/dy (t, x, y, p, u)``."""
        return ca.Function("jac_g_y", self.arguments, [ca.densify(self.jac_g_y_sym)], ARGUMENT_NAMES, ["jac_g_y"])

    @cached_property
    def jacobians_fn(self) -> ca.Function:
        """Dense ``(df/dx, df/dy, dg/dx, dg/dy)(t, x, y, p, u)``."""
        return ca.Function("jacobians", self.arguments, [ca.densify(j) for j in self.partials_sym])

    @cached_property
    def partials_sym(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """``(df/dx, df/dy, dg/dx, dg/dy)`` as sparse SX."""
        f, g = self.coupled
        return tuple(ca.jacobian(e, v) for e in (f, g) for v in (self.x_sym, self.y_sym))  # type: ignore[return-value]

    @cached_property
    def sparse_jacobians_fn(self) -> ca.Function:
        """Sparse ``(df/dx, df/dy, dg/dx, dg/dy)(t, x, y, p, u)``: for large models, whose dense
        partial Jacobians would not fit (the analysis's operators, :mod:`symdae.structure`)."""
        return ca.Function("sparse_jacobians", self.arguments, list(self.partials_sym))

    @cached_property
    def structural_entries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, ca.Function]:
        """The entries of ``df/dx`` inside each submodel's diagonal block that depend on the
        parameters only (on none of ``t``, ``x``, ``y``, ``u``): their rows, columns, owning
        submodel, and ``values(p)`` (the structural split, :mod:`symdae.splits.strategies`).
        One dependency sweep over all entries (``which_depends``), once per set of equations."""
        jx = self.partials_sym[0]
        rows, cols = (np.asarray(a, dtype=np.int64) for a in jx.sparsity().get_triplet())
        owner = np.repeat(np.arange(len(self.submodels)), [s.x.numel() for s in self.submodels])
        entries = jx.nz[:]
        if len(rows):
            variables = ca.vertcat(self.t_sym, self.x_sym, self.y_sym, self.u_sym)
            depends = np.asarray(ca.which_depends(entries, variables, 1, True), dtype=bool)
            keep = np.flatnonzero((owner[rows] == owner[cols]) & ~depends)
        else:
            keep = np.zeros(0, dtype=np.int64)
        values = entries[keep.tolist()] if len(keep) else ca.SX(0, 1)
        return rows[keep], cols[keep], owner[rows[keep]], ca.Function("structural_entries", [self.p_sym], [values])

    @cached_property
    def coupled_rows(self) -> tuple[int, ...]:
        """The rows of ``f`` that are not linear in ``x`` with constant coefficients (ascending).

        A row is *linear* when it depends on none of ``t``, ``y``, ``u``, its ``x``-Jacobian
        depends on the parameters only and it has no constant term (it vanishes at
        ``x = 0``, structurally).  On every other row, ``f = J_lin(p) x`` exactly
        (:attr:`linear_jacobian_fn`), so ``N = f - S x`` is exactly zero there for a split
        ``S`` with the same rows, and the stepper evaluates only these rows of ``f``."""
        f = self.coupled[0]
        n = f.shape[0]
        other = ca.vertcat(self.t_sym, self.y_sym, self.u_sym)
        coupled = set(ca.jacobian(f, other).sparsity().get_triplet()[0]) if other.numel() else set()
        jx = self.partials_sym[0]
        rows, _cols = jx.sparsity().get_triplet()
        variables = ca.vertcat(self.x_sym, other)
        # One dependency sweep over all the entries, and the constant terms found in CasADi
        # (depends_on and is_zero entry by entry were quadratic and slow, issue 20).
        depends = ca.which_depends(jx, variables, 1, True) if rows else []
        coupled.update(r for r, dep in zip(rows, depends, strict=True) if dep)
        at_zero = ca.substitute(f, self.x_sym, ca.DM.zeros(self.x_sym.shape)) if n else f
        coupled.update(ca.sparsify(at_zero).sparsity().row())
        return tuple(sorted(coupled))

    @cached_property
    def linear_rows(self) -> tuple[int, ...]:
        """The rows of ``f`` that are not :attr:`coupled_rows`."""
        coupled = set(self.coupled_rows)
        return tuple(r for r in range(self.x_sym.numel()) if r not in coupled)

    @cached_property
    def linear_jacobian_fn(self) -> ca.Function:
        """``J_lin(p)``: the ``x``-Jacobian of the :attr:`linear_rows` of ``f`` (sparse), ``f = J_lin x`` there."""
        rows = list(self.linear_rows)
        J = self.partials_sym[0][rows, :] if rows else ca.SX(0, self.x_sym.numel())
        return ca.Function("linear_jacobian", [self.p_sym], [J])

    @cached_property
    def read_states(self) -> tuple[int, ...]:
        """The states (ascending) that the :attr:`coupled_rows` of ``f`` and the outputs ``g`` read."""
        rows = list(self.coupled_rows)
        exprs = ca.vertcat(self.coupled[0][rows], self.coupled[1]) if rows else self.coupled[1]
        read = {v.element_hash() for v in ca.symvar(exprs)}
        return tuple(k for k, xk in enumerate(self.x_sym.nonzeros()) if xk.element_hash() in read)

    @property
    def arguments(self) -> list[ca.SX]:
        """The symbols of :data:`ARGUMENT_NAMES`: ``(t, x, y, p, u)``."""
        return [self.t_sym, self.x_sym, self.y_sym, self.p_sym, self.u_sym]


@dataclass(frozen=True)
class System:
    """A coupled system of submodels (immutable).

    Create it with :meth:`System.couple`; derive variants with :meth:`with_parameters`.

    Attributes
    ----------
    name
        Model name (identifier; used for generated code).
    submodels
        The submodels, in order.
    connections
        Global input name -> global output name.
    parameters
        Global parameter name -> value, sorted by name.
    t0
        Initial time.
    source
        File the system was loaded from.
    inputs
        External inputs (model-level signals that submodel inputs connect to), in
        declaration order: the order of ``u``.
    declared_outputs
        States and outputs (global names) that form the model's interface.
    """

    name: str
    submodels: tuple[Submodel, ...]
    connections: Mapping[str, str]
    parameters: Mapping[str, float]
    t0: float = 0.0
    source: str = "<python>"
    description: str = ""
    inputs: tuple[ExternalInput, ...] = ()
    declared_outputs: tuple[DeclaredOutput, ...] = ()
    equations: Equations | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.equations is None:
            syms = {k: psym for s in self.submodels for k, (psym, _) in s.params.items()}
            object.__setattr__(self, "equations", Equations(tuple(self.submodels), self.connections,
                                                            {k: syms[k] for k in sorted(syms)},
                                                            tuple(i.name for i in self.inputs)))

    # ------------------------------------------------------------------ building
    @classmethod
    def couple(
        cls,
        name: str,
        submodels: Sequence[Submodel],
        connections: Mapping[str, str] | Iterable[tuple[str, str]],
        t0: float = 0.0,
        source: str = "<python>",
        description: str = "",
        inputs: Sequence[ExternalInput] = (),
        outputs: Sequence[DeclaredOutput] = (),
    ) -> System:
        """Couple submodels by connecting inputs to outputs or external inputs (by global name).

        ``connections`` maps a submodel input (``"mast.Tq"``) to a submodel output
        (``"blades.domega1"``) or to the name of an external input (``"torque"``); it may
        also be a sequence of ``(input, source)`` pairs.  ``outputs`` declares the states
        and outputs of the model's interface.

        Raises
        ------
        CouplingError
            Unknown names, inputs connected twice or left unconnected, an external input
            connected to an output, an unknown or repeated name in ``outputs``.
        ModelError
            Duplicate submodel names, a shared time symbol missing, clashing parameters,
            an external input named like a parameter or given twice.
        """
        check_name(name, "model", f"{source}, field 'model.name'")
        t0 = check_value(t0, "t0", f"{source}, field 'model.t0'")
        subs = tuple(submodels)
        if not subs:
            raise ModelError(f"{source}: the model has no submodels")
        dup = sorted(n for n, k in Counter(s.name for s in subs).items() if k > 1)
        if dup:
            raise ModelError(f"{source}: duplicate submodel name(s) {', '.join(dup)}")
        t = subs[0].t
        for s in subs[1:]:
            if not ca.is_equal(s.t, t):
                raise ModelError(f"{source}, submodel '{s.name}': all submodels must share one time symbol")
        external = _external_inputs(inputs, source)
        interface = tuple(outputs)
        inputs = {s.global_name(u): s for s in subs for u in s.inputs}
        outputs = {s.global_name(y) for s in subs for y in s.outputs}
        conns: dict[str, str] = {}
        pairs = connections.items() if isinstance(connections, Mapping) else connections
        for inp, out in pairs:
            if inp in external:
                raise CouplingError(f"{source}, field 'connections.\"{inp}\"': '{inp}' is an external input of the model; "
                                    "it is set from outside (simulate --input, an FMU input), not connected to an output")
            if inp not in inputs:
                hint = " (it is an output; connections read 'input = output')" if inp in outputs else ""
                raise CouplingError(f"{source}, field 'connections': '{inp}' is not an input of any submodel{hint}")
            if out not in outputs and out not in external:
                raise CouplingError(_unknown_source(source, inp, out, subs, outputs, set(inputs), external))
            if inp in conns:
                raise CouplingError(f"{source}, field 'connections.\"{inp}\"': input '{inp}' connected twice "
                                    f"(to '{conns[inp]}' and to '{out}'); connect each input exactly once")
            conns[inp] = out
        driving = set(conns.values())
        unused = [n for n in external if n not in driving]
        if unused:
            log.warning("%s: external input(s) %s drive no submodel input", source, ", ".join(unused))
        missing = [i for i in inputs if i not in conns]
        if missing:
            raise CouplingError(
                f"{source}, field 'connections': input(s) {', '.join(missing)} left unconnected; "
                "add a line '\"<input>\" = \"<submodel.output>\"' for each"
            )
        params: dict[str, float] = {}
        syms: dict[str, ca.SX] = {}
        for s in subs:
            for pname, (psym, pval) in s.params.items():
                # The model-level parameters reach every submodel as the same object: skip CasADi then.
                if pname in syms and syms[pname] is not psym and not ca.is_equal(syms[pname], psym):
                    raise ModelError(f"{source}, submodel '{s.name}': parameter '{pname}' declared twice with different symbols")
                syms[pname] = psym
                params[pname] = pval
        clash = sorted(set(external) & set(params))
        if clash:
            raise ModelError(f"{source}, field 'inputs.{clash[0]}': external input '{clash[0]}' has the name of a parameter")
        x_names = {s.global_name(v) for s in subs for v in s.states}
        declared = _declared_outputs(interface, x_names | outputs, source)
        order = sorted(params)
        return cls(
            name=name,
            submodels=subs,
            connections=conns,
            parameters={k: params[k] for k in order},
            t0=float(t0),
            source=source,
            description=description,
            inputs=tuple(external.values()),
            declared_outputs=declared,
            equations=Equations(subs, conns, {k: syms[k] for k in order}, tuple(external)),
        )

    def with_parameters(self, **overrides: float) -> System:
        """Return a copy with some parameter values replaced (``Ks=3e6``).

        Names are global (``Ks``, ``tank1.k``); a bare local name is accepted when it
        identifies exactly one parameter.  The copy shares :attr:`equations` (all the
        symbolic work) with this system, so it reuses the same generated library.

        Raises
        ------
        ParameterError
            Unknown or ambiguous name, or a non-finite value.
        """
        values = dict(self.parameters)
        for key, value in overrides.items():
            gname = self.resolve_parameter(key)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"{self.source}: parameter '{key}' must be a number, got {value!r:.40}") from None
            if not math.isfinite(v):
                raise ParameterError(f"{self.source}: parameter '{key}' must be finite, got {value!r}")
            values[gname] = v
        return replace(self, parameters=values)

    def resolve_parameter(self, key: str) -> str:
        """Map a user-typed parameter name to its global name."""
        if key in self.parameters:
            return key
        matches = [p for p in self.parameters if p.rsplit(".", 1)[-1] == key]
        if len(matches) == 1:
            return matches[0]
        known = ", ".join(self.parameters) or "none"
        if matches:
            raise ParameterError(f"{self.source}: parameter '{key}' is ambiguous ({', '.join(matches)}); use the full name")
        raise ParameterError(f"{self.source}: unknown parameter '{key}' (parameters: {known})")

    # ------------------------------------------------------------------ names and sizes
    @property
    def x_names(self) -> tuple[str, ...]:
        """Global state names in the global ordering."""
        return self.equations.x_names

    @property
    def y_names(self) -> tuple[str, ...]:
        """Global output names in the global ordering."""
        return self.equations.y_names

    @cached_property
    def x_index(self) -> Mapping[str, int]:
        """Global state name -> index in ``x``."""
        return {n: i for i, n in enumerate(self.x_names)}

    @property
    def y_index(self) -> Mapping[str, int]:
        """Global output name -> index in ``y``."""
        return self.equations.y_index

    @property
    def n_x(self) -> int:
        return len(self.x_names)

    @property
    def n_y(self) -> int:
        return len(self.y_names)

    @cached_property
    def state_blocks(self) -> tuple[slice, ...]:
        """Slice of ``x`` owned by each submodel, in order."""
        out, k = [], 0
        for s in self.submodels:
            out.append(slice(k, k + s.n_x))
            k += s.n_x
        return tuple(out)

    @cached_property
    def x0(self) -> np.ndarray:
        """Initial states, evaluated with the current parameter values."""
        if not self.n_x:
            return np.zeros(0)
        x0 = buffered(self.equations.x0_fn)(self.p_values).ravel()
        bad = np.flatnonzero(~np.isfinite(x0))
        if bad.size:
            name = self.x_names[bad[0]]
            sub, var = name.split(".", 1)
            raise ModelError(f"{self.source}, submodel '{sub}', field 'states.{var}': initial value is not finite ({x0[bad[0]]}) with the current parameter values")
        return x0

    # ------------------------------------------------------------------ symbolic DAE
    @property
    def t_sym(self) -> ca.SX:
        return self.equations.t_sym

    @property
    def x_sym(self) -> ca.SX:
        return self.equations.x_sym

    @property
    def y_sym(self) -> ca.SX:
        return self.equations.y_sym

    @property
    def p_sym(self) -> ca.SX:
        """The parameter symbols, in the order of :attr:`parameters` (sorted global names)."""
        return self.equations.p_sym

    @cached_property
    def p_values(self) -> np.ndarray:
        """The parameter values, in the order of :attr:`parameters` (read-only)."""
        p = np.array(list(self.parameters.values()), dtype=float)
        p.setflags(write=False)
        return p

    @property
    def u_sym(self) -> ca.SX:
        """External input symbols, in the order of :attr:`inputs` (column, possibly empty)."""
        return self.equations.u_sym

    @cached_property
    def u_names(self) -> tuple[str, ...]:
        """External input names, in the order of ``u``."""
        return tuple(i.name for i in self.inputs)

    @cached_property
    def u_defaults(self) -> np.ndarray:
        """Default values of the external inputs (used where no signal drives them)."""
        return np.array([i.default for i in self.inputs], dtype=float)

    @property
    def n_u(self) -> int:
        return len(self.inputs)

    def with_inputs(self, values: np.ndarray) -> System:
        """A copy whose external inputs default to ``values`` (order of ``u``): the system
        at a driven input's value, e.g. for the consistent outputs at the start of a run.

        Raises
        ------
        ModelError
            Wrong length or a non-finite value.
        """
        v = np.asarray(values, dtype=float).ravel()
        if v.shape != (self.n_u,):
            raise ModelError(f"{self.source}: {v.size} input value(s) given, the model has {self.n_u} ({', '.join(self.u_names)})")
        return replace(self, inputs=tuple(replace(i, default=float(val)) for i, val in zip(self.inputs, v, strict=True)))

    @property
    def f_sym(self) -> ca.SX:
        """Full right-hand side ``f(t, x, y, p, u)`` as SX (``u``: the external inputs)."""
        return self.equations.coupled[0]

    @property
    def g_sym(self) -> ca.SX:
        """Outputs ``g(t, x, y, p, u)`` as SX."""
        return self.equations.coupled[1]

    def numeric(self, expr: ca.SX) -> ca.SX:
        """Substitute the current parameter values into an expression."""
        if not self.p_sym.numel():
            return expr
        return ca.substitute(expr, self.p_sym, ca.DM(self.p_values))

    @cached_property
    def S_declared(self) -> np.ndarray:
        """Block-diagonal declared stiff part: the submodels' ``S_i`` (zero blocks where none)."""
        return buffered(self.equations.S_fn)(self.p_values)

    def at_default_inputs(self, expr: ca.SX) -> ca.SX:
        """Substitute the parameter values and the inputs' defaults into an expression."""
        e = self.numeric(expr)
        return ca.substitute(e, self.u_sym, ca.DM(self.u_defaults)) if self.n_u else e

    # ------------------------------------------------------------------ numeric functions
    def _function(self, what: str, exprs: Sequence[ca.SX], names: Sequence[str]) -> ca.Function:
        """``<model>_<what>(t, x, y)``: parameters substituted, inputs at their defaults."""
        return ca.Function(f"{self.name}_{what}", [self.t_sym, self.x_sym, self.y_sym],
                           [self.at_default_inputs(e) for e in exprs], ["t", "x", "y"], list(names))

    @cached_property
    def f(self) -> ca.Function:
        """``f(t, x, y)`` with parameters substituted and inputs at their defaults (full right-hand side)."""
        return self._function("f", [self.f_sym], ["f"])

    @cached_property
    def g(self) -> ca.Function:
        """``g(t, x, y)`` with parameters substituted and inputs at their defaults."""
        return self._function("g", [self.g_sym], ["g"])

    @cached_property
    def jac_g_y(self) -> ca.Function:
        """Exact ``dg/dy (t, x, y)`` (dense), parameters substituted, inputs at their defaults."""
        return self._function("jac_g_y", [ca.densify(self.equations.jac_g_y_sym)], ["jac_g_y"])

    @cached_property
    def driven(self) -> DrivenFunctions:
        """``f``, ``g`` and ``dg/dy`` of ``(t, x, y, u)``, parameters substituted: what a run
        with driven inputs evaluates (the reference backend)."""
        args, io = [self.t_sym, self.x_sym, self.y_sym, self.u_sym], ["t", "x", "y", "u"]
        mk = lambda what, e: ca.Function(f"{self.name}_{what}_u", args, [self.numeric(e)], io, [what])  # noqa: E731
        return DrivenFunctions(f=mk("f", self.f_sym), g=mk("g", self.g_sym),
                               jac_g_y=mk("jac_g_y", ca.densify(self.equations.jac_g_y_sym)))

    def _u(self, u: np.ndarray | None) -> np.ndarray:
        return self.u_defaults if u is None else np.asarray(u, dtype=float)

    def jacobians(self, t: float, x: np.ndarray, y: np.ndarray, u: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Numeric ``(df/dx, df/dy, dg/dx, dg/dy)`` at a point (``u``: the inputs, default their defaults)."""
        return buffered(self.equations.jacobians_fn)(t, x, y, self.p_values, self._u(u))  # type: ignore[return-value]

    def sparse_jacobians(self, t: float, x: np.ndarray, y: np.ndarray,
                         u: np.ndarray | None = None) -> tuple[sp.csc_matrix, sp.csc_matrix, sp.csc_matrix, sp.csc_matrix]:
        """Numeric sparse ``(df/dx, df/dy, dg/dx, dg/dy)`` at a point (SciPy CSC matrices)."""
        out = self.equations.sparse_jacobians_fn(t, x, y, self.p_values, self._u(u))
        return tuple(sp.csc_matrix(m.sparse()) for m in out)  # type: ignore[return-value]

    def rhs(self, t: float, x: np.ndarray, y: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Numeric ``f(t, x, y, u)`` (the parametric Function at :attr:`p_values`; ``u`` default: the inputs' defaults)."""
        return np.array(self.equations.f_fn(t, x, y, self.p_values, self._u(u)), dtype=float).ravel()

    def outputs(self, t: float, x: np.ndarray, y: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Numeric ``g(t, x, y, u)`` (the parametric Function at :attr:`p_values`; ``u`` default: the inputs' defaults)."""
        return np.array(self.equations.g_fn(t, x, y, self.p_values, self._u(u)), dtype=float).ravel()

    def output_jacobian(self, t: float, x: np.ndarray, y: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Numeric dense ``dg/dy (t, x, y, u)`` (the parametric Function at :attr:`p_values`)."""
        return np.array(self.equations.jac_g_y_fn(t, x, y, self.p_values, self._u(u)), dtype=float).reshape(self.n_y, self.n_y)

    def describe(self) -> str:
        """One line: name, sizes, parameters."""
        ps = ", ".join(f"{k}={v:g}" for k, v in self.parameters.items())
        us = f", n_u={self.n_u}" if self.n_u else ""
        return f"{self.name}: {len(self.submodels)} submodel(s), n_x={self.n_x}, n_y={self.n_y}{us}; {ps}"


#: At most this many names are listed in a message (then "and N more").
_LISTED = 12


def _listing(names: Sequence[str]) -> str:
    """``a, b, c`` (``none`` if empty; the first :data:`_LISTED` and a count beyond them)."""
    more = f" and {len(names) - _LISTED} more" if len(names) > _LISTED else ""
    return (", ".join(names[:_LISTED]) or "none") + more


def _unknown_source(source: str, inp: str, out: str, subs: Sequence[Submodel], outputs: set[str], inputs: set[str],
                    external: Mapping[str, ExternalInput]) -> str:
    """The message for the connection ``inp = out`` whose ``out`` is neither an output nor an external input.

    Says what ``out`` is when it is a state or an input, lists the outputs of the submodel
    it names and the close matches among all outputs and external inputs.
    """
    sub_name, _, local = str(out).partition(".")  # a Python model may pass a non-string
    owner = next((s for s in subs if s.name == sub_name), None)
    is_state = owner is not None and local in owner.states
    if is_state:
        head = f"'{out}' is a state of submodel '{sub_name}', not an output: inputs connect to outputs"
    else:
        hint = " (it is an input; connections read 'input = output')" if out in inputs else ""
        ext = f" or an external input ({_listing(list(external))})" if external else ""
        head = f"'{out}' is not an output of any submodel{ext}{hint}"
    parts = [head]
    if owner is not None:
        parts.append(f"outputs of {sub_name}: {_listing([owner.global_name(y) for y in owner.outputs])}")
    close = difflib.get_close_matches(str(out), sorted(outputs | set(external)), n=3)
    if close:
        parts.append(f"close matches: {', '.join(close)}")
    remedy = (f". To connect the state, give {sub_name} an output that returns it (e.g. {local}_out = \"{local}\") "
              f"and connect '{inp}' to '{sub_name}.{local}_out'") if is_state else ""
    return f"{source}, field 'connections.\"{inp}\"': " + "; ".join(parts) + remedy


def _external_inputs(inputs: Sequence[ExternalInput], source: str) -> dict[str, ExternalInput]:
    """Name -> external input, or :class:`ModelError` for a name given twice."""
    out: dict[str, ExternalInput] = {}
    for inp in inputs:
        if inp.name in out:
            raise ModelError(f"{source}, field 'inputs.{inp.name}': external input '{inp.name}' declared twice")
        out[inp.name] = inp
    return out


def _declared_outputs(declared: Sequence[DeclaredOutput], known: set[str], source: str) -> tuple[DeclaredOutput, ...]:
    """Check that every declared output is a state or output, once; :class:`CouplingError` otherwise."""
    seen: set[str] = set()
    for d in declared:
        if d.name not in known:
            close = difflib.get_close_matches(d.name, sorted(known), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise CouplingError(f"{source}, field 'outputs.\"{d.name}\"': '{d.name}' is not a state or output of any "
                                f"submodel{hint}; declared outputs are global names such as 'submodel.variable'")
        if d.name in seen:
            raise CouplingError(f"{source}, field 'outputs.\"{d.name}\"': output '{d.name}' declared twice")
        seen.add(d.name)
    return tuple(declared)

