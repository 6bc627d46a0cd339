"""(Re)compute the cached rotor references with common.reference (the one way references are made).

Independent of symdae's time integration: the MONOLITHIC rotor model
models/rotor_monolithic.toml (thesis Appendix C.2, Remark C.2.12) is an ODE without
outputs; it is integrated with SciPy's ``solve_ivp`` (DOP853, rtol = 1e-13, atol = 1e-15,
``t_eval`` on the output grid, rhs JIT-compiled by CasADi), with two cross-checks
(DOP853 at rtol 1e-11, CVODES at reltol 1e-12) and, with ``--check-radau``, SciPy Radau at
the same tolerances (minutes); see common.make_reference.  The checks are recorded in the
folder's ``reference_info.json`` and printed.

Run from the repository root::

    .venv/bin/python benchmarks/make_rotor_reference.py                 # all five Ks, benchmarks/data/
    .venv/bin/python benchmarks/make_rotor_reference.py --ks 3e4 --copy-to tests/regression/data/rotor_reference_ks3e4.csv

Output: CSV with header ``t,phi1,phi2,phi3,phi4`` (lag angles of the four blades, rad),
one row per grid point ``t = 0, dt, ..., until``, 17 significant digits, at
common.reference_path (``benchmarks/data/`` for the default grid dt = 0.01, T = 10).
Parameters: the model files' defaults except Ks (phi1(0) = 0.01).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ks", type=float, nargs="*", help="stiffness levels (default: all five)")
    ap.add_argument("--until", type=float, default=common.T_END)
    ap.add_argument("--dt", type=float, default=common.DT_OUT)
    ap.add_argument("--check-radau", action="store_true", help="also integrate with Radau and record the difference (slow)")
    ap.add_argument("--copy-to", type=Path, help="with one --ks: also copy the CSV here (e.g. the regression test's data)")
    args = ap.parse_args(argv)
    levels = tuple(args.ks) if args.ks else common.KS_LEVELS
    if args.copy_to and len(levels) != 1:
        ap.error("--copy-to needs exactly one --ks")
    for Ks in levels:
        common.reference(Ks, args.dt, args.until, recompute=True, check_radau=args.check_radau)
    if args.copy_to:
        args.copy_to.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(common.reference_path(levels[0], args.dt, args.until), args.copy_to)
        common.log(f"copied to {args.copy_to}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
