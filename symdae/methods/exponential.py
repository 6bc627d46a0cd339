"""Explicit exponential Runge-Kutta methods (thesis Section 2.3).

Coefficients are written with ``phi(k, c, w) = w * phi_k(c hS)`` (thesis (2.3.9a/b)); the
stepping scheme is the one documented in :mod:`symdae.methods.tableau`.  Every tableau was
cross-checked against the cached-operator branch of ``expRK_operators`` and the
``perform_step!`` stage formulas in SciML OrdinaryDiffEq.jl
(``lib/OrdinaryDiffEqExponentialRK/src/exponential_rk_caches.jl`` and
``exponential_rk_perform_step.jl``) and against Hochbruck & Ostermann (2005a, 2010).

Embedded solutions (error estimates; :attr:`~symdae.methods.tableau.Method.embedded`) use
the FSAL stage ``N_s = N(t_n + h, x_{n+1})`` (``c_s = 1``), which the next step needs as its
stage 0, so the estimate costs no evaluation of ``f`` (except the estimate stage of ETDRK4
and HochOst4, below).  They mirror the classical pairs of
:mod:`symdae.methods.classical`: exponential Euler with the exponential trapezoidal rule on
``(N_0, N_s)`` (order 2, [HO10] Example 2.6), which is also the embedded solution of ETD2RK
and the ``etd2_c2`` family (order 2: for ETD2RK it replaces the last stage, at ``c = 1``,
by the FSAL stage), and ETD3RK with its own weights but the last stage at ``c = 1`` replaced
by the FSAL stage (order 2): the estimate is ``x_{n+1} - xhat = h b_last(hS) (N_last - N_s)``.
That construction compares two stages at the same time and does not see the time dependence
of ``N``; ETDRK4 and HochOst4 therefore have an extra stage at ``c = 3/4`` (``b = 0``, run
only where the error is estimated) and embedded weights that are exact for ``N`` cubic in
time (order 3; :func:`_cubic_estimate`).  The weights are phi-functions of ``hS``,
bounded for any ``hS`` with spectrum in the left half-plane, so the estimate stays meaningful
on stiff problems where a classical estimate of the same stages would not (the parabolic
test of ``tests/convergence/test_error_estimate.py``).
"""

from __future__ import annotations

import math

from symdae.errors import MethodError
from symdae.methods.tableau import Entry, Method, lincomb, phi

_ORDINARYDIFFEQ = "SciML OrdinaryDiffEq.jl expRK_operators (cached branch)"

EXPEULER: Method = Method(
    name="expeuler",
    aliases=("heerk1", "eerk1", "exponential_euler", "norsett_euler"),
    order=1,
    exponential=True,
    c=(0.0,),
    a=((),),
    b=(phi(1),),
    source=f"exponential Euler, thesis Section 2.3.3 / [HO10] Example 2.12; {_ORDINARYDIFFEQ} NorsettEuler",
    embedded=(lincomb((1.0, phi(1)), (-1.0, phi(2))), phi(2)),
    embedded_order=2,
)


def _etd2_family(c2: float, name: str, aliases: tuple[str, ...], source: str) -> Method:
    """Second-order two-stage family of thesis Lemma 2.3.47 / tableau before Cor. 2.3.51."""
    if not (math.isfinite(c2) and c2 > 0.0):
        raise MethodError(f"etd2_c2 needs a finite node c2 > 0, got {c2!r}")
    return Method(
        name=name,
        aliases=aliases,
        order=2,
        exponential=True,
        c=(0.0, float(c2)),
        a=((), (phi(1, c2, c2),)),
        b=(lincomb((1.0, phi(1)), (-1.0 / c2, phi(2))), phi(2, 1.0, 1.0 / c2)),
        source=source,
        # The FSAL stage replaces the last stage when c2 = 1 (ETD2RK); otherwise the exponential
        # trapezoidal rule on (N_0, N_s).
        embedded=(lincomb((1.0, phi(1)), (-1.0, phi(2))), (), phi(2)),
        embedded_order=2,
    )


def etd2_c2(c2: float) -> Method:
    """Member ``c2`` of the second-order EERK family (thesis (2.3.48)-(2.3.50), [HO10] Ex. 2.18).

    Tableau: ``a21 = c2 phi_1(c2 hS)``, ``b1 = phi_1 - phi_2 / c2``, ``b2 = phi_2 / c2``.

    Parameters
    ----------
    c2 : float
        Second node, ``c2 > 0``; ``c2 = 1`` is ETD2RK (Corollary 2.3.51).

    Returns
    -------
    Method
        Named ``"etd2_c2(<c2>)"``.

    Raises
    ------
    MethodError
        If ``c2`` is not a finite positive number.
    """
    return _etd2_family(
        float(c2),
        name=f"etd2_c2({float(c2)!r})",
        aliases=(),
        source="thesis Lemma 2.3.47, eqs. (2.3.48)-(2.3.50); [HO10] Example 2.18",
    )


ETD2RK: Method = _etd2_family(
    1.0,
    name="etd2rk",
    aliases=("heerk2", "eerk2", "etdrk2", "exp_trapezoidal"),
    source=(
        "explicit exponential trapezoidal rule / Cox-Matthews ETD2RK, thesis Corollary 2.3.51, "
        f"[HO10] Example 2.6; {_ORDINARYDIFFEQ} ETDRK2 (b1 = phi1 - phi2; the public EXPINT "
        "etd2rk.m is reported to use phi1 - 2 phi2, a bug not followed here)"
    ),
)

ETD3RK: Method = Method(
    name="etd3rk",
    aliases=("heerk3", "eerk3", "etdrk3"),
    order=3,
    exponential=True,
    c=(0.0, 0.5, 1.0),
    a=(
        (),
        (phi(1, 0.5, 0.5),),
        (phi(1, 1.0, -1.0), phi(1, 1.0, 2.0)),
    ),
    b=(
        lincomb((1.0, phi(1)), (-3.0, phi(2)), (4.0, phi(3))),
        lincomb((4.0, phi(2)), (-8.0, phi(3))),
        lincomb((-1.0, phi(2)), (4.0, phi(3))),
    ),
    source=(
        "Cox-Matthews ETD3RK, [HO05a] eq. (5.13), thesis Section 2.3.5 (the thesis prints "
        f"b1 = 4phi3 - 2phi2 + phi1, a typo: sum b_i = phi_1 needs -3phi2); {_ORDINARYDIFFEQ} ETDRK3. "
        "Classical order 3; stiff order 2 only: condition 5 of Table 2.3.10 fails (psi_2,3 != 0)"
    ),
    embedded=(
        lincomb((1.0, phi(1)), (-3.0, phi(2)), (4.0, phi(3))),
        lincomb((4.0, phi(2)), (-8.0, phi(3))),
        (),
        lincomb((-1.0, phi(2)), (4.0, phi(3))),
    ),
    embedded_order=2,
)

def _estimate_stage_row(stages: int, half: int) -> tuple[Entry, ...]:
    """The row of an estimate stage at ``c = 3/4`` after ``stages`` stages (its ``b`` is zero):
    the exponential quadrature through stage 0 (c = 0), stage ``half`` (c = 1/2) and stage 3
    (c = 1 in both methods below), exact for ``N`` quadratic in time (stage order 3:
    ``sum_j a_j c_j^k / k! = c^(k+1) phi_(k+1)(c hS)``, ``k = 0, 1, 2``)."""
    row: list[Entry] = [()] * stages
    row[0] = lincomb((0.75, phi(1, 0.75)), (-1.6875, phi(2, 0.75)), (1.6875, phi(3, 0.75)))
    row[3] = lincomb((-0.5625, phi(2, 0.75)), (1.6875, phi(3, 0.75)))
    row[half] = lincomb((2.25, phi(2, 0.75)), (-3.375, phi(3, 0.75)))
    return tuple(row)


def _cubic_estimate(stages: int, half: tuple[int, ...], last: int) -> tuple[Entry, ...]:
    """Embedded weights on stage 0 (c = 0), the stages ``half`` (c = 1/2, sharing their weight
    equally), the estimate stage ``last`` (c = 3/4) and the FSAL stage (c = 1): the exponential
    quadrature that is exact for cubics in
    time (``sum_i bhat_i c_i^k / k! = phi_(k+1)(hS)``, ``k = 0 .. 3``).  The methods' own weights
    (Simpson's nodes 0, 1/2, 1) are exact only to quadratics for ``S != 0``, so the estimate sees
    the time dependence of ``N`` (a forcing, an input; everything with S = J), which the
    construction "last stage replaced by the FSAL stage" does not (issue 24)."""
    w: list[Entry] = [()] * (stages + 1)
    w[0] = lincomb((1.0, phi(1)), (-13.0 / 3.0, phi(2)), (12.0, phi(3)), (-16.0, phi(4)))
    for i in half:
        w[i] = lincomb((12.0 / len(half), phi(2)), (-56.0 / len(half), phi(3)), (96.0 / len(half), phi(4)))
    w[last] = lincomb((-32.0 / 3.0, phi(2)), (64.0, phi(3)), (-128.0, phi(4)))
    w[stages] = lincomb((3.0, phi(2)), (-20.0, phi(3)), (48.0, phi(4)))
    return tuple(w)


ETDRK4: Method = Method(
    name="etdrk4",
    aliases=("cox_matthews4", "etd4rk"),
    order=4,
    exponential=True,
    c=(0.0, 0.5, 0.5, 1.0, 0.75),
    a=(
        (),
        (phi(1, 0.5, 0.5),),
        ((), phi(1, 0.5, 0.5)),
        (lincomb((1.0, phi(1)), (-1.0, phi(1, 0.5))), (), phi(1, 0.5)),
        _estimate_stage_row(4, 2),
    ),
    b=(
        lincomb((1.0, phi(1)), (-3.0, phi(2)), (4.0, phi(3))),
        lincomb((2.0, phi(2)), (-4.0, phi(3))),
        lincomb((2.0, phi(2)), (-4.0, phi(3))),
        lincomb((-1.0, phi(2)), (4.0, phi(3))),
        (),
    ),
    source=(
        "Cox-Matthews ETDRK4 (J. Comput. Phys. 176, 2002), [HO05a] Section 5; "
        "a41 = (hS/4) phi_1(hS/2)^2 rewritten exactly as phi_1(hS) - phi_1(hS/2); "
        f"{_ORDINARYDIFFEQ} ETDRK4. Classical order 4; stiff order 2 only: conditions 1-4 of "
        "Table 2.3.10 hold, 5-9 fail (known order reduction on stiff problems)"
    ),
    embedded=_cubic_estimate(5, half=(1, 2), last=4),
    embedded_order=3,
)

_A52 = lincomb((0.5, phi(2, 0.5)), (-1.0, phi(3)), (0.25, phi(2)), (-0.5, phi(3, 0.5)))
_A54 = lincomb((0.25, phi(2, 0.5)), (-1.0, _A52))

HOCHOST4: Method = Method(
    name="hochost4",
    aliases=("heerk4", "eerk4", "hochost"),
    order=4,
    exponential=True,
    c=(0.0, 0.5, 0.5, 1.0, 0.5, 0.75),
    a=(
        (),
        (phi(1, 0.5, 0.5),),
        (lincomb((0.5, phi(1, 0.5)), (-1.0, phi(2, 0.5))), phi(2, 0.5)),
        (lincomb((1.0, phi(1)), (-2.0, phi(2))), phi(2), phi(2)),
        (lincomb((0.5, phi(1, 0.5)), (-2.0, _A52), (-1.0, _A54)), _A52, _A52, _A54),
        _estimate_stage_row(5, 4),
    ),
    b=(
        lincomb((1.0, phi(1)), (-3.0, phi(2)), (4.0, phi(3))),
        (),
        (),
        lincomb((-1.0, phi(2)), (4.0, phi(3))),
        lincomb((4.0, phi(2)), (-8.0, phi(3))),
        (),
    ),
    source=(
        "Hochbruck-Ostermann 5-stage order 4, [HO05b] / [HO10] p. 229, thesis EERK4 "
        f"(Section 2.3.5, a52 as printed there); {_ORDINARYDIFFEQ} HochOst4. Stiff order 4: "
        "conditions 1-5, 8, 9 of Table 2.3.10 hold, 6 and 7 in the weakened form psi_4(0) = 0, "
        "sum_i b_i(0) psi_3,i(hS) = 0 of [HO05b]"
    ),
    embedded=_cubic_estimate(6, half=(4,), last=5),
    embedded_order=3,
)

EXPONENTIAL_METHODS: tuple[Method, ...] = (EXPEULER, ETD2RK, ETD3RK, HOCHOST4, ETDRK4)
