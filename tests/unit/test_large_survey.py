"""The survey of a large model costs O(nnz) per sample (issue 22, part 3): J is an operator,
the spectral radii come from ARPACK, and no dense amplification matrix is formed (the dense
h_max grid took more than 20 minutes on the elastic rotor at n = 206; now seconds)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from symdae.analysis.choice import analyze
from symdae.analysis.sampling import PRELIMINARY_STEPS, backoff, sample_points
from symdae.codegen.cc import DEFAULT_OPT, optimisation
from symdae.export import export_plan, unit_flags
from symdae.spectra import DENSE_EIG_MAX, largest_eigenvalues, spectral_radius
from symdae.model.loader import load
from symdae.runtime.plan import RunOptions
from symdae.structure import newton_outputs, reduced_jacobian, reduced_jacobian_operator

ROOT = Path(__file__).resolve().parents[2]


def test_arpack_agrees_with_dense_eigenvalues() -> None:
    rng = np.random.default_rng(3)
    n = DENSE_EIG_MAX + 100
    A = sp.random(n, n, density=0.02, random_state=rng, format="csr") + sp.diags(np.linspace(-1e3, -1.0, n))
    dense = np.linalg.eigvals(A.toarray())
    dense = dense[np.argsort(-np.abs(dense))]
    lam = largest_eigenvalues(A, 6)
    np.testing.assert_allclose(np.abs(lam), np.abs(dense[:6]), rtol=1e-8)
    assert spectral_radius(A) == pytest.approx(abs(dense[0]), rel=1e-8)
    assert spectral_radius(sp.csr_matrix((n, n))) == 0.0


def test_the_operator_is_the_reduced_jacobian() -> None:
    s = load(ROOT / "models" / "elastic_rotor.py", modes=2)
    x = s.x0 + 1e-3 * np.arange(s.n_x)
    y = newton_outputs(s, 0.3, x)
    J, op = reduced_jacobian(s, 0.3, x, y), reduced_jacobian_operator(s, 0.3, x, y)
    v = np.cos(np.arange(s.n_x))
    np.testing.assert_allclose(op @ v, J @ v, rtol=1e-12, atol=1e-12 * np.max(np.abs(J @ v)))
    np.testing.assert_allclose(op.rmatvec(v), J.T @ v, rtol=1e-12, atol=1e-12 * np.max(np.abs(J.T @ v)))


def test_a_large_model_is_surveyed_without_dense_eigenproblems() -> None:
    s = load(ROOT / "models" / "heat.py", n=DENSE_EIG_MAX + 50)
    rep = analyze(s, "heerk4", step=0.05, samples=2, preliminary=0.2)
    assert not rep.J_samples and len(rep.eig_J) > 0
    J0 = reduced_jacobian(s, s.t0, s.x0, newton_outputs(s, s.t0, s.x0))
    rho = float(np.max(np.abs(np.linalg.eigvals(J0))))
    assert rep.candidates[0].rho_J == pytest.approx(rho, rel=1e-3)  # the largest over both samples
    for c in rep.candidates:
        assert math.isnan(c.h_max) and math.isnan(c.leak)
    chosen = rep.chosen_candidate
    assert chosen.trial is not None and chosen.trial.failure is None and "not computed for a large model" in rep.reason


def test_the_declared_split_is_built_from_its_nonzeros_only() -> None:
    """benchmarks/large_model_stack.py: at n_x = 31 000 a densified symbolic S(p) took more than
    14 GB before the run started; S(p) is now sparse, filled into a zero matrix."""
    chain = load(ROOT / "models" / "chain.py", n=30)
    assert chain.equations.S_fn.sparsity_out(0).nnz() == 0
    assert not np.any(chain.S_declared) and chain.S_declared.shape == (chain.n_x, chain.n_x)
    rotor = load(ROOT / "models" / "rotor.toml")
    S = rotor.S_declared
    assert rotor.equations.S_fn.sparsity_out(0).nnz() < rotor.n_x ** 2
    dense = np.asarray(__import__("casadi").densify(rotor.equations.S_fn(rotor.p_values)), dtype=float)
    np.testing.assert_array_equal(S, dense)


def test_no_dense_stability_prediction_above_the_dense_limit(caplog: pytest.LogCaptureFixture) -> None:
    """An export of a model above DENSE_EIG_MAX states is not held up by O(n^3) eigenvalues per
    trial step (as the survey, it has no h_max there): it goes out with a warning."""

    chain = load(ROOT / "models" / "chain.py", n=105)
    assert chain.n_x > DENSE_EIG_MAX
    with caplog.at_level("WARNING"):
        plan = export_plan(chain, RunOptions("heerk4", 1e-4, 1e-2, force=True), "declared")
    assert plan.h_max_hint is None
    assert "without a stability check" in caplog.text


def test_the_fmu_compiles_large_units_with_the_backends_flags() -> None:
    """The FMU's binary: generated units of 8000 instructions or more at -O1 -fno-thread-jumps,
    as the compiled backend's build (the whole FMU at -O3 would not compile the 31 000-state
    chain within the compiler's time box)."""

    plan = export_plan(load(ROOT / "models" / "chain.py", n=600), RunOptions("heerk4", 1e-4, 1e-2, force=True), "declared")
    flags = unit_flags(plan)
    assert flags["chain_model.c"] == optimisation(10**6) != DEFAULT_OPT
    small = export_plan(load(ROOT / "models" / "msd.toml"), RunOptions("heerk4", 1e-2, 1.0, force=True), "declared")
    assert set(unit_flags(small).values()) == {DEFAULT_OPT}


def test_the_compiler_gets_the_hard_stack_limit() -> None:
    """cc1 overflowed the default 8 MiB on the 7.3 MB unit of the 31 000-state chain
    (benchmarks/large_model_stack.py); symdae.codegen.cc runs its compiler with soft = hard."""

    code = ("import resource; from symdae.codegen.cc import _run; "
            "resource.setrlimit(resource.RLIMIT_STACK, (8 << 20, resource.getrlimit(resource.RLIMIT_STACK)[1])); "
            "print(_run(['sh', '-c', 'ulimit -s; ulimit -H -s'], 'x').stdout.split())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    soft, hard = eval(out)  # noqa: S307 (our own list of two strings)
    assert soft == hard


def test_the_preliminary_run_backs_off_from_a_budgeted_step() -> None:
    """2000 steps over the preliminary length first, then step and span 4x smaller per failure,
    never below the step 0.5 / rho(J - S) (the old fixed choice)."""
    assert backoff(1e-6, 1.0) == [(5e-4, 1.0), (1.25e-4, 0.25), (3.125e-5, 0.0625), (7.8125e-6, 0.015625),
                                  (1.953125e-6, 0.00390625), (1e-6, 0.0009765625)]
    assert backoff(1e-3, 1.0) == [(1e-3, 1.0)]
    assert all(span / h <= PRELIMINARY_STEPS * (1 + 1e-12) for h, span in backoff(1e-7, 2.0))  # within the budget


def test_a_coupled_stiff_model_is_sampled_over_the_whole_preliminary_run() -> None:
    """The finite-element rotor (15 elements per blade): rho(J - S) = 3.4e3 would ask for
    h = 1.5e-4 (6800 steps); the first budgeted attempt (h = 5e-4, the declared split with its
    modal blades) is stable, and the samples span the requested unit of time."""
    system = load(ROOT / "models/beam_rotor.py", elements=15)
    points = sample_points(system)
    assert len(points) == 5 and math.isclose(points[-1][0], system.t0 + 1.0)
    assert all(np.all(np.isfinite(x)) for _, x, _ in points)
