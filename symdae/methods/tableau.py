"""Butcher tableaux of (exponential) explicit Runge-Kutta methods.

A coefficient ``a_ij(hS)`` or ``b_i(hS)`` of an explicit exponential Runge-Kutta method
(thesis Section 2.3, Butcher tableau after (2.3.5)) is a linear combination of
phi-functions (thesis (2.3.9a), (2.3.9b)); it is stored as a tuple of :class:`Term`, each
``Term(weight, k, c)`` meaning ``weight * phi_k(c h S)``.  A classical tableau entry
``a_ij`` is ``Term(a_ij, 1, 0.0)`` because ``phi_1(0) = 1``; a zero entry is ``()``.

Stepping scheme
---------------
For ``x' = S x + fbar(t, x, y)``, ``y = g(t, x, y)`` one step of size ``h`` from
``(t_n, x_n)`` reads, with the matrices of :class:`Coefficients` built from ``hS``,

.. code-block:: text

    X_i     = E[i] x_n + h * sum_{j<i} A[i][j] N_j,           i = 0..s-1
    Y_i     = solution of y = g(t_n + c_i h, X_i, y)          (half-explicit stage)
    N_j     = fbar(t_n + c_j h, X_j, Y_j)
    x_{n+1} = E_end x_n + h * sum_i B[i] N_i

with ``E[i] = exp(c_i hS)`` and ``E_end = exp(hS)``.  This is thesis (2.3.3); because of the
row-sum conditions (2.3.4) it equals the thesis's working form (2.3.6)
``X_i = x_n + h sum_j a_ij(hS) (N_j + S x_n)``, ``x_{n+1} = x_n + h sum_i b_i(hS) (N_i + S x_n)``,
and OrdinaryDiffEq.jl's ``U_i = u_n + h sum_j a_ij (N(U_j) + A u_n)``.  For a classical
method ``S`` is zero (the whole right-hand side is in ``fbar``), every ``E`` is the identity
and ``A``, ``B`` are scalar multiples of ``I``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NoReturn

import numpy as np

from symdae.errors import MethodError
from symdae.methods.phi import phi_blockwise, phi_functions, phi_scalar

#: A tableau entry: ``sum(t.weight * phi_{t.k}(t.c * hS) for t in entry)``.
Entry = tuple["Term", ...]
#: ``table[c][k] = phi_k(c hS)`` as an array (matrix, or a grid of scalars).
PhiTable = Mapping[float, np.ndarray]

#: Scalar sample points for the self-check of exponential tableaux (incl. 0 and complex).
_SAMPLE_Z = np.array([0.0, 1e-9, -0.5, 0.3 + 1.7j, -4.0 + 2.0j, 6.0j, -20.0])
_RTOL = 1e-10
_MAX_CHECKED_ORDER = 4


@dataclass(frozen=True)
class Term:
    """``weight * phi_k(c h S)``, one summand of a tableau coefficient.

    Parameters
    ----------
    weight : float
        Scalar factor.
    k : int
        Index of the phi-function, ``k >= 0``.
    c : float
        Scaling of the argument (``phi_{k,l}`` of thesis (2.3.9b) is ``Term(1, k, c_l)``).
    """

    weight: float
    k: int
    c: float

    def __post_init__(self) -> None:
        if not isinstance(self.k, int) or self.k < 0:
            raise MethodError(f"Term index k must be a non-negative int, got {self.k!r}")
        if not (math.isfinite(self.weight) and math.isfinite(self.c)):
            raise MethodError(f"Term weight and c must be finite, got {self!r}")


def lincomb(*parts: tuple[float, Entry]) -> Entry:
    """Return ``sum_m w_m * entry_m`` as a merged entry (equal ``(k, c)`` terms combined).

    Parameters
    ----------
    *parts : (float, Entry)
        Weights and entries to combine.

    Returns
    -------
    Entry
        Terms sorted by ``(c, k)``; terms whose weights cancel are dropped.
    """
    weights: dict[tuple[float, int], float] = {}
    for factor, entry in parts:
        for term in entry:
            key = (term.c, term.k)
            weights[key] = weights.get(key, 0.0) + factor * term.weight
    return tuple(Term(w, k, c) for (c, k), w in sorted(weights.items()) if w != 0.0)


def phi(k: int, c: float = 1.0, weight: float = 1.0) -> Entry:
    """Single-term entry ``weight * phi_k(c h S)`` (shorthand for writing tableaux)."""
    return (Term(float(weight), k, float(c)),)


@dataclass(frozen=True)
class Coefficients:
    """Evaluated coefficients of a method for one ``hS`` (or one grid of scalar ``hσ``).

    Attributes
    ----------
    E : tuple of ndarray
        ``E[i] = exp(c_i hS)``, ``i = 0..s-1``.
    E_end : ndarray
        ``exp(hS)``.
    A : tuple of tuple of ndarray
        ``A[i][j] = a_ij(hS)`` for ``j < i`` (row ``i`` has ``i`` entries).
    B : tuple of ndarray
        ``B[i] = b_i(hS)``.
    D : tuple of ndarray
        Error weights ``D[i] = b_i(hS) - bhat_i(hS)``, ``i = 0..s`` (``b_s = 0``): the local
        error estimate of a step is ``h sum_i D[i] N_i``, with ``N_s`` the FSAL stage at
        ``(t_n + h, x_{n+1})`` (see :attr:`Method.embedded`); empty without an embedded solution.

    Notes
    -----
    Arrays are ``(n, n)`` matrices from :meth:`Method.coefficients`, or arrays of the
    grid's shape from :meth:`Method.scalar_coefficients`.
    """

    E: tuple[np.ndarray, ...]
    E_end: np.ndarray
    A: tuple[tuple[np.ndarray, ...], ...]
    B: tuple[np.ndarray, ...]
    D: tuple[np.ndarray, ...] = ()

    def matrices(self) -> tuple[np.ndarray, ...]:
        """Every coefficient in one tuple: ``E``, ``E_end``, the rows of ``A``, ``B``, ``D``."""
        return (*self.E, self.E_end, *(a for row in self.A for a in row), *self.B, *self.D)

    def with_matrices(self, values: Sequence[np.ndarray]) -> Coefficients:
        """The same layout holding ``values`` (one per coefficient, in the order of :meth:`matrices`)."""
        if len(values) != len(self.matrices()):
            raise MethodError(f"{len(values)} coefficient values for {len(self.matrices())} coefficients")
        it = iter(values)

        def take(k: int) -> tuple[np.ndarray, ...]:
            return tuple(next(it) for _ in range(k))

        E, E_end = take(len(self.E)), next(it)
        return Coefficients(E=E, E_end=E_end, A=tuple(take(len(row)) for row in self.A), B=take(len(self.B)),
                            D=take(len(self.D)))


@dataclass(frozen=True)
class Method:
    """An explicit (exponential) Runge-Kutta method; validates itself on construction.

    Attributes
    ----------
    name : str
        Canonical lower-case name, e.g. ``"hochost4"``.
    aliases : tuple of str
        Further lower-case names, e.g. ``("heerk4", "eerk4")``.
    order : int
        Classical (non-stiff) order, i.e. the order for bounded ``||hS||``; validated via
        the order conditions of the underlying Runge-Kutta method at ``hS = 0``.  The stiff
        order (thesis Table 2.3.10) can be lower and is stated in ``source``.
    exponential : bool
        ``False`` for classical tableaux (every term ``Term(w, 1, 0.0)``).
    c : tuple of float
        Nodes, ``c[0] == 0``.
    a : tuple of tuple of Entry
        Strictly lower triangular coefficients: ``a[i]`` has ``i`` entries.
    b : tuple of Entry
        Weights.
    source : str
        Where the coefficients come from and which implementation they were checked against.
    embedded : tuple of Entry
        Weights ``bhat_0..bhat_s`` of the embedded solution used for the error estimate, over
        the ``s`` stages and one more, the FSAL stage ``N_s = N(t_n + h, x_{n+1}, y_{n+1})``
        (``c_s = 1``, ``a_sj = b_j``), which the next step needs anyway as its stage 0: so the
        estimate costs no extra evaluation of ``f`` beyond stages whose ``b_i`` is zero (the
        estimate's own, :attr:`solution_stages`).  The pair ``(b, bhat)`` is checked as the
        ``s + 1``-stage method :meth:`fsal_method` (row sums (2.3.4) and order conditions up to
        ``embedded_order``).  Empty: no error estimate.
    embedded_order : int
        Classical order of the embedded solution (0 without one).

    Raises
    ------
    MethodError
        On malformed shapes, ``c[0] != 0``, a classical method with non-constant terms,
        violated row-sum conditions (2.3.4) or violated order conditions of the underlying
        Runge-Kutta method (``hS = 0``) up to ``order``.

    Notes
    -----
    The derived tables (:attr:`phi_order`, :attr:`error_entries`, :attr:`distinct_c`,
    :attr:`values_at_zero`) are computed once per method: a method is immutable, and a
    state-following split evaluates coefficients every step.
    """

    name: str
    aliases: tuple[str, ...]
    order: int
    exponential: bool
    c: tuple[float, ...]
    a: tuple[tuple[Entry, ...], ...]
    b: tuple[Entry, ...]
    source: str
    embedded: tuple[Entry, ...] = ()
    embedded_order: int = 0

    def __post_init__(self) -> None:
        self._check_shapes()
        self._check_terms()
        self._check_row_sums()
        self._check_underlying_order()
        self._check_embedded()

    # ------------------------------------------------------------------ properties
    @property
    def stage_count(self) -> int:
        """Number of stages ``s``."""
        return len(self.c)

    @cached_property
    def without_estimate(self) -> Method:
        """The same method without its embedded solution (fixed steps without the error estimate)."""
        return dataclasses.replace(self, embedded=(), embedded_order=0)

    @cached_property
    def solution_stages(self) -> int:
        """The stages the solution needs: up to the last with a weight ``b_i``; the later ones
        (``b_i = 0``) serve only the embedded solution and run only where the error is estimated."""
        return 1 + max((i for i, b in enumerate(self.b) if b), default=self.stage_count - 1)

    @cached_property
    def phi_order(self) -> int:
        """Largest phi-function index used by any coefficient."""
        return max((t.k for entry in self._entries() for t in entry), default=1)

    @cached_property
    def error_entries(self) -> tuple[Entry, ...]:
        """``d_i = b_i - bhat_i``, ``i = 0..s`` (``b_s = 0``): the estimate is ``h sum_i d_i(hS) N_i``."""
        if not self.embedded:
            return ()
        b = tuple(self.b) + ((),)
        return tuple(lincomb((1.0, bi), (-1.0, ei)) for bi, ei in zip(b, self.embedded, strict=True))

    @property
    def estimate_order(self) -> int:
        """The power of ``h`` in the local error estimate, ``min(order, embedded_order) + 1``
        (0 without an embedded solution): the exponent the step-size controller uses.  When
        both orders are equal the estimate has the order of the local error but is not its
        leading term (it measures the same order through other elementary differentials)."""
        return min(self.order, self.embedded_order) + 1 if self.embedded else 0

    def fsal_method(self) -> Method:
        """The embedded solution as an ``s + 1``-stage method: the stages, the FSAL stage
        (``c_s = 1``, ``a_s = b``) and the weights :attr:`embedded`."""
        if not self.embedded:
            self._fail("has no embedded solution")
        return Method(
            name=f"{self.name}_embedded",
            aliases=(),
            order=self.embedded_order,
            exponential=self.exponential,
            c=(*self.c, 1.0),
            a=(*self.a, tuple(self.b)),
            b=tuple(self.embedded),
            source=f"embedded solution of {self.name}",
        )

    @cached_property
    def values_at_zero(self) -> np.ndarray:
        """``C(0) = sum_t w_t / k_t!`` of every coefficient (``phi_k(0) = 1/k!``), in the order of
        :meth:`Coefficients.matrices`: the scalars of the coefficients at ``hS = 0``."""
        return np.array([float(v) for v in self.scalar_coefficients(np.zeros(())).matrices()])

    @cached_property
    def distinct_c(self) -> tuple[float, ...]:
        """Sorted argument scalings needed: term ``c`` values, the nodes ``c_i`` and ``1.0``."""
        values = {float(ci) for ci in self.c} | {1.0}
        values |= {t.c for entry in self._entries() for t in entry}
        return tuple(sorted(values))

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, table: PhiTable) -> Coefficients:
        """Assemble :class:`Coefficients` from a table ``table[c][k] = phi_k(c hS)``.

        Parameters
        ----------
        table : mapping of float to ndarray
            Must contain every value of :attr:`distinct_c` with at least
            ``phi_order + 1`` leading entries.

        Returns
        -------
        Coefficients
        """
        missing = [c for c in self.distinct_c if c not in table or len(table[c]) <= self.phi_order]
        if missing:
            raise MethodError(f"{self.name}: phi table lacks c={missing} or orders up to {self.phi_order}")
        zero = np.zeros_like(table[1.0][0])

        def value(entry: Entry) -> np.ndarray:
            return sum((t.weight * table[t.c][t.k] for t in entry), zero)

        return Coefficients(
            E=tuple(table[float(ci)][0] for ci in self.c),
            E_end=table[1.0][0],
            A=tuple(tuple(value(e) for e in row) for row in self.a),
            B=tuple(value(e) for e in self.b),
            D=tuple(value(e) for e in self.error_entries),
        )

    def coefficients(self, hS: np.ndarray, phis: PhiTable | None = None) -> Coefficients:
        """Coefficient matrices for the step matrix ``hS`` (scheme in the module docstring).

        Parameters
        ----------
        hS : ndarray, shape (n, n)
            Step size times the linear part.  Must be zero for classical methods.
        phis : mapping, optional
            Precomputed ``phi_blockwise(hS, self.distinct_c, 1.0, self.phi_order)``.

        Returns
        -------
        Coefficients
            ``(n, n)`` matrices.

        Raises
        ------
        MethodError
            If a classical method gets a nonzero ``hS`` (its right-hand side must be in
            ``fbar``), or ``phis`` lacks required entries.
        """
        hS = np.atleast_2d(np.asarray(hS))
        if not self.exponential and np.any(hS != 0):
            raise MethodError(
                f"{self.name} is a classical method: pass hS = 0 and put S x into fbar"
            )
        if phis is None:
            phis = phi_blockwise(hS, self.distinct_c, 1.0, self.phi_order)
        return self.evaluate(phis)

    def lowrank_coefficients(self, V: np.ndarray, hL: np.ndarray, Wt: np.ndarray) -> Coefficients:
        """Coefficient matrices for the rank-r step matrix ``hS = V hL Wt^T`` with ``Wt^T V = I_r``,
        from matrix functions of the r x r ``hL`` only.

        Every coefficient is a combination ``C(Z) = sum_t w_t phi_{k_t}(c_t Z)`` of the entire
        functions ``phi_k(Z) = sum_{j>=0} Z^j / (j+k)!`` (:mod:`symdae.methods.phi`).  Since
        ``(V hL Wt^T)^j = V hL^j Wt^T`` for ``j >= 1`` (``Wt^T V = I_r``), the power series give

        .. math::

            C(V\\,hL\\,\\tilde W^T) = C(0)\\, I_n + V \\big(C(hL) - C(0)\\, I_r\\big) \\tilde W^T,
            \\qquad C(0) = \\sum_t w_t / k_t!,

        the low-rank identity for matrix functions (Higham, *Functions of Matrices*, SIAM
        2008, Theorem 1.35, with ``A = V``, ``B = hL Wt^T``, ``BA = hL``; the series argument
        needs no inverse of ``hL``).  So the phi-functions are evaluated for the r x r
        ``c hL`` (:func:`~symdae.methods.phi.phi_functions`) and each coefficient costs one
        rank-r product, instead of ``expm`` of the ``(p+1) n`` augmented matrix per ``c``.

        Parameters
        ----------
        V : ndarray, shape (n, r)
            Right basis.
        hL : ndarray, shape (r, r)
            Step size times the core.
        Wt : ndarray, shape (n, r)
            Left basis with ``Wt^T V = I_r`` (not checked: the identity uses it as exact).

        Returns
        -------
        Coefficients
            ``(n, n)`` matrices, equal to :meth:`coefficients` of ``V hL Wt^T`` up to round-off.

        Raises
        ------
        MethodError
            If the shapes do not fit or the method is classical (``hS`` must be zero then).
        """
        V, Wt, hL = np.atleast_2d(np.asarray(V)), np.atleast_2d(np.asarray(Wt)), np.atleast_2d(np.asarray(hL))
        (n, r) = V.shape
        if hL.shape != (r, r) or Wt.shape != (n, r):
            raise MethodError(f"{self.name}: low-rank factors of shapes V {V.shape}, hL {hL.shape}, Wt {Wt.shape} do not fit")
        if not self.exponential and np.any(hL != 0):
            raise MethodError(f"{self.name} is a classical method: pass hS = 0 and put S x into fbar")
        at_zero = self.values_at_zero[:, None, None]
        core = self.evaluate({c: phi_functions(c * hL, self.phi_order) for c in self.distinct_c})
        lifted = at_zero * np.eye(n) + V @ (np.stack(core.matrices()) - at_zero * np.eye(r)) @ Wt.T
        return core.with_matrices(tuple(lifted))

    def scalar_coefficients(self, z: complex | np.ndarray) -> Coefficients:
        """Coefficients at scalar arguments ``z = hσ`` (vectorised over any array shape).

        For classical methods the coefficients are constants and ``z`` only sets the shape.
        """
        z = np.asarray(z)
        table = {c: phi_scalar(c * z, self.phi_order) for c in self.distinct_c}
        return self.evaluate(table)

    # ------------------------------------------------------------------ validation
    def _entries(self) -> tuple[Entry, ...]:
        return tuple(e for row in self.a for e in row) + tuple(self.b) + tuple(self.embedded)

    def _fail(self, message: str) -> NoReturn:
        raise MethodError(f"method {self.name!r}: {message}")

    def _check_shapes(self) -> None:
        s = len(self.c)
        if not self.name or self.name != self.name.lower() or any(al != al.lower() for al in self.aliases):
            self._fail("name and aliases must be non-empty lower-case strings")
        if s == 0 or self.c[0] != 0.0:
            self._fail("needs at least one stage and c[0] == 0 (explicit method)")
        if len(self.a) != s or any(len(row) != i for i, row in enumerate(self.a)):
            self._fail("a must be strictly lower triangular: row i has exactly i entries")
        if len(self.b) != s:
            self._fail(f"b must have {s} entries, got {len(self.b)}")
        if not 1 <= self.order <= _MAX_CHECKED_ORDER:
            self._fail(f"order must be between 1 and {_MAX_CHECKED_ORDER}, got {self.order}")

    def _check_terms(self) -> None:
        for entry in self._entries():
            if not isinstance(entry, tuple) or not all(isinstance(t, Term) for t in entry):
                self._fail(f"every coefficient must be a tuple of Term, got {entry!r}")
            if not self.exponential and any(t.k != 1 or t.c != 0.0 for t in entry):
                self._fail("classical coefficients must consist of Term(w, 1, 0.0) only")

    def _check_row_sums(self) -> None:
        """Row-sum conditions (2.3.4): ``sum_j a_ij = c_i phi_1(c_i z)``, ``sum_i b_i = phi_1(z)``."""
        sample_z = _SAMPLE_Z if self.exponential else np.zeros(1)
        tables: list[PhiTable] = [{c: phi_scalar(c * sample_z, self.phi_order) for c in self.distinct_c}]
        if self.exponential:
            Z = np.random.default_rng(20240601).standard_normal((3, 3))
            tables.append(phi_blockwise(Z, self.distinct_c, 1.0, self.phi_order))
        for table in tables:
            coef = self.evaluate(table)
            zero = np.zeros_like(coef.E_end)
            for i, ci in enumerate(self.c):
                self._require_close(sum(coef.A[i], zero), ci * table[float(ci)][1], f"row sum of a[{i}]")
            self._require_close(sum(coef.B, zero), table[1.0][1], "sum of b")

    def _require_close(self, got: np.ndarray, want: np.ndarray, what: str) -> None:
        if not np.allclose(got, want, rtol=_RTOL, atol=_RTOL):
            self._fail(f"{what} violates the conditions (2.3.4): max error {np.max(np.abs(got - want)):.3e}")

    def _check_embedded(self) -> None:
        """The embedded weights span the stages and the FSAL stage; as a method they are valid."""
        if not self.embedded:
            if self.embedded_order:
                self._fail("embedded_order is set but there are no embedded weights")
            return
        if len(self.embedded) != self.stage_count + 1:
            self._fail(f"embedded weights need {self.stage_count + 1} entries (stages and the FSAL stage), got {len(self.embedded)}")
        if all(not d for d in self.error_entries):
            self._fail("the embedded weights equal the method's: the error estimate would vanish")
        self.fsal_method()

    def _check_underlying_order(self) -> None:
        """Classical order conditions (rooted trees up to order 4) of the tableau at ``hS = 0``."""
        coef = self.scalar_coefficients(np.zeros(()))
        s = self.stage_count
        A = np.zeros((s, s))
        for i, row in enumerate(coef.A):
            A[i, :i] = [float(np.real(v)) for v in row]
        b = np.array([float(np.real(v)) for v in coef.B])
        c = np.asarray(self.c, dtype=float)
        for order, tree, condition, rhs in _BUTCHER_TREES:
            lhs = float(condition(A, b, c))
            if order <= self.order and not math.isclose(lhs, rhs, rel_tol=_RTOL, abs_tol=_RTOL):
                self._fail(f"order condition {tree} = {rhs:.6g} fails ({lhs:.6g}) at hS = 0")


#: Classical order conditions ``(order, tree, lhs(A, b, c), rhs)`` for rooted trees up to order 4.
_BUTCHER_TREES: tuple[tuple[int, str, Callable[[np.ndarray, np.ndarray, np.ndarray], float], float], ...] = (
    (1, "sum b", lambda A, b, c: b.sum(), 1.0),
    (2, "sum b c", lambda A, b, c: b @ c, 1 / 2),
    (3, "sum b c^2", lambda A, b, c: b @ c**2, 1 / 3),
    (3, "sum b A c", lambda A, b, c: b @ A @ c, 1 / 6),
    (4, "sum b c^3", lambda A, b, c: b @ c**3, 1 / 4),
    (4, "sum b c A c", lambda A, b, c: (b * c) @ A @ c, 1 / 8),
    (4, "sum b A c^2", lambda A, b, c: b @ A @ c**2, 1 / 12),
    (4, "sum b A A c", lambda A, b, c: b @ A @ A @ c, 1 / 24),
)


def classical_method(
    name: str,
    aliases: tuple[str, ...],
    order: int,
    c: tuple[float, ...],
    a: tuple[tuple[float, ...], ...],
    b: tuple[float, ...],
    source: str,
    embedded: tuple[float, ...] = (),
    embedded_order: int = 0,
) -> Method:
    """Build a classical :class:`Method` from a scalar Butcher tableau.

    Each nonzero scalar ``a_ij`` becomes ``(Term(a_ij, 1, 0.0),)``, zeros become ``()``;
    ``embedded`` are the scalar weights of :attr:`Method.embedded`.
    """

    def entry(value: float) -> Entry:
        return (Term(float(value), 1, 0.0),) if value != 0 else ()

    return Method(
        name=name,
        aliases=aliases,
        order=order,
        exponential=False,
        c=tuple(float(ci) for ci in c),
        a=tuple(tuple(entry(v) for v in row) for row in a),
        b=tuple(entry(v) for v in b),
        source=source,
        embedded=tuple(entry(v) for v in embedded),
        embedded_order=embedded_order,
    )
