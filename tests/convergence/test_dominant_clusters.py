"""Dominant splits of rank above 2: whole clusters of near-equal eigenvalue moduli (issue 22).

``tests/data/four_blades.py``: a hub with four stiff blades whose stiffness moves with the hub
angle, so ``J`` has a cluster of eight moduli (four pairs, |lambda| ~ 1.1e3) above the slow ones
(1.7) and no gap of 4 below rank 8. The dominant split finds rank 8, tracks it in both backends
alike (the C stepper's general-rank update: an LU of ``Wb^T Vb`` and the triangular
``R L0 R^-1``; the low-rank phi-functions by the dense kernel on the 8 x 8 core), keeps the
order of heerk4 (fitted 4.95 and 4.97 over h = 1e-3, 5e-4, 2.5e-4), and is more accurate than the
frozen ``full`` split at the same step (measured at h = 2.5e-4: 8.0e-6 against 7.6e-5; ``relinearised``
6.3e-7). Reference: ``relinearised`` at h = 2.5e-5 (10x finer than the finest step compared; its error is
about 1e-4 of the compared runs' by the order).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from symdae.codegen.build import has_compiler
from symdae.metrics import rms_errors
from symdae.model.loader import load
from symdae.simulate import simulate
from symdae.splits import make_split

pytestmark = pytest.mark.skipif(not has_compiler(), reason="needs a C compiler")

MODEL = Path(__file__).resolve().parents[1] / "data" / "four_blades.py"
STEPS = (1e-3, 5e-4, 2.5e-4)
UNTIL = 1.0


@pytest.fixture(scope="module")
def system():  # noqa: ANN201
    return load(MODEL)


@pytest.fixture(scope="module")
def reference(system):  # noqa: ANN001, ANN201
    return simulate(system, method="heerk4", step=2.5e-5, until=UNTIL, split="relinearised", every=40).x


def test_the_rank_is_the_whole_cluster(system) -> None:  # noqa: ANN001
    split = make_split(system, "dominant")
    assert split.tracking.rank == 8
    assert "rank-8" in split.reason


def test_rank_8_tracking_keeps_the_order_and_the_backends_agree(system, reference) -> None:  # noqa: ANN001
    errors = []
    for h in STEPS:
        every = int(round(1e-3 / h))
        x = simulate(system, method="heerk4", step=h, until=UNTIL, split="dominant", every=every).x
        if h == STEPS[0]:  # the reference backend runs the same rank-8 update in NumPy
            ref = simulate(system, method="heerk4", step=h, until=UNTIL, split="dominant", backend="python", every=every).x
            assert np.abs(x - ref).max() <= 1e-11 * np.abs(ref).max()
        errors.append(rms_errors(x, reference).thesis)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.5), (errors, orders)


def test_the_cluster_is_worth_tracking(system, reference) -> None:  # noqa: ANN001
    dominant = simulate(system, method="heerk4", step=2.5e-4, until=UNTIL, split="dominant", every=4).x
    full = simulate(system, method="heerk4", step=2.5e-4, until=UNTIL, split="full", every=4).x
    assert rms_errors(dominant, reference).thesis * 5 < rms_errors(full, reference).thesis
