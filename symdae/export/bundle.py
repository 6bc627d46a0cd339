"""Deployment export: a self-contained C bundle (no Python, no CasADi at run time).

``export_bundle`` returns the files; ``write_bundle`` writes them.  The bundle holds the
generated model functions, the stepper, the deployment API (``sd_sim.h``), the baked
coefficients and default parameter values (``sd_data.c``), the initial state and ``S`` as
functions of the parameters (``<model>_params.c``), an example ``main.c`` that simulates to
a given end time and prints CSV (``-p NAME=VALUE`` sets a parameter), a ``Makefile`` and a
README.  The split is the one :func:`symdae.simulate` runs (by default the analysis's
choice; splits that follow the solution up to ``TRACK_NX_MAX`` states).  Parameters stay
run-time data: ``sd_sim_init_p`` takes them, and a stale ``S`` never runs
(:func:`recomputed_parameters`: the declared ``S(p)`` and its coefficients are recomputed in
C, tracking splits form ``S`` at the parameters in use, any other constant split refuses the
parameters its ``S`` depends on).  Output is deterministic.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from pathlib import Path

import casadi as ca
import numpy as np

from symdae.analysis.choice import recommended_split
from symdae.codegen.emit import CASADI_OPTIONS, SIM_FILES, c_doubles, c_ints, model_sources, stepper_sources
from symdae.codegen.cc import optimisation
from symdae.codegen.functions import TRACK_NX_MAX, model_functions
from symdae.codegen.units import model_units
from symdae.errors import CodegenError, MethodError, SplitError, option
from symdae.model.system import System
from symdae.runtime.binding import SdMethod, SdOptions, SdSplit, SdTableau
from symdae.spectra import DENSE_EIG_MAX
from symdae.runtime.coeff_table import TableauData, pack_method
from symdae.runtime.layout import BlockLayout, baked_set, block_layout, zero_group_coefficients
from symdae.runtime.plan import BLOWUP_FACTOR, Plan, RunOptions, make_plan
from symdae.simulate import with_prediction
from symdae.splits import FOLLOWING, Split, make_split
from symdae.splits.types import SplitKind
from symdae.version import __version__

log = logging.getLogger(__name__)

_MAIN = r"""/* Example: simulate from t0 to T_END and print CSV (t, states, outputs).
 * Usage: ./{prog} [-p NAME=VALUE]... [T_END={t_end}] [EVERY=1]
 *   -p NAME=VALUE  set a parameter (global name; repeatable; default values in sd_data.c)
 *   EVERY          print every k-th step */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sd_sim.h"

static sd_sim sim;                                     /* static: no heap, no large stack frame */
static double memory[SD_SIM_MEMORY / sizeof(double)];  /* the integrator's memory (sd_stepper.h) */

static void row(void) {{
    printf("%.17g", sim.t);
    for (int i = 0; i < sd_sim_nx(); ++i) printf(",%.17g", sd_sim_x(&sim, i));
    for (int i = 0; i < sd_sim_ny(); ++i) printf(",%.17g", sd_sim_y(&sim, i));
    printf("\n");
}}

/* "NAME=VALUE" into p; 0, or 1 with a message naming the option. */
static int set_param(double* p, const char* item) {{
    const char* eq = strchr(item, '=');
    char name[128];
    if (!eq || eq == item || (size_t)(eq - item) >= sizeof name) {{
        fprintf(stderr, "-p %s: expected NAME=VALUE\n", item);
        return 1;
    }}
    memcpy(name, item, (size_t)(eq - item));
    name[eq - item] = '\0';
    const int k = sd_sim_p_index(name);
    if (k < 0) {{
        fprintf(stderr, "-p %s: unknown parameter '%s' (parameters:", item, name);
        for (int i = 0; i < sd_sim_np(); ++i) fprintf(stderr, " %s", sd_sim_p_name(i));
        fprintf(stderr, ")\n");
        return 1;
    }}
    char* end = 0;
    const double v = strtod(eq + 1, &end);
    if (end == eq + 1 || *end != '\0' || !isfinite(v)) {{
        fprintf(stderr, "-p %s: the value of '%s' must be a finite number\n", item, name);
        return 1;
    }}
    p[k] = v;
    return 0;
}}

int main(int argc, char** argv) {{
    double p[SD_NP + 1];
    sd_sim_p_defaults(p);
    int a = 1;
    for (; a < argc && strcmp(argv[a], "-p") == 0; a += 2) {{
        if (a + 1 >= argc) {{
            fprintf(stderr, "-p needs NAME=VALUE\n");
            return 1;
        }}
        if (set_param(p, argv[a + 1])) return 1;
    }}
    const double t_end = argc > a ? atof(argv[a]) : {t_end};
    const long every = argc > a + 1 ? atol(argv[a + 1]) : 1;
    const int rc0 = sd_sim_init_p(&sim, memory, sizeof memory, NULL, p);
    if (rc0 == SD_SIM_FIXED_PARAMETER) {{
        fprintf(stderr, "-p %s=%.17g: the split baked into this bundle holds S for %s = %.17g (S depends on it); export "
                "again with that value, or with the declared split or one that follows the solution\n",
                sd_sim_p_name(sim.bad_p), p[sim.bad_p], sd_sim_p_name(sim.bad_p), sd_default_p[sim.bad_p]);
        return 2;
    }}
    if (rc0) {{
        fprintf(stderr, "initialisation failed (code %d): output %d\n", sd_sim_fail(&sim)->kind, sd_sim_fail(&sim)->index);
        return 2;
    }}
    printf("t");
    for (int i = 0; i < sd_sim_nx(); ++i) printf(",%s", sd_sim_x_name(i));
    for (int i = 0; i < sd_sim_ny(); ++i) printf(",%s", sd_sim_y_name(i));
    printf("\n");
    row();
    const long n_steps = (long)((t_end - sd_t0) / sd_sim_h() + 0.5);
    for (long n = 1; n <= n_steps; ++n) {{
        int rc = sd_sim_step(&sim);
        if (rc) {{
            const sd_fail* e = sd_sim_fail(&sim);
            fprintf(stderr, "step %ld (t = %g) failed with code %d at %s %s = %g\n", e->step, e->time, rc,
                    e->is_output ? "output" : "state", e->is_output ? sd_sim_y_name(e->index) : sd_sim_x_name(e->index),
                    e->value);
            return 3;
        }}
        if (n % every == 0 || n == n_steps) row();
    }}
    return 0;
}}
"""

_MAKEFILE = """# Build the {name} simulator: needs only a C compiler and libm.
CC ?= cc
CFLAGS ?= -O2 -std=gnu99 -Wall
SRC = {sources}

{prog}: $(SRC) sd_model.h sd_stepper.h sd_sim.h sd_data.h
\t$(CC) $(CFLAGS) -o $@ $(SRC) -lm

clean:
\trm -f {prog}

.PHONY: clean
"""

_README = """# {name}: exported symdae simulator

Generated by symdae {version} (CasADi {casadi}) from `{source}`.
Method `{method}`, fixed step h = {h!r}, split `{split}`; parameters: {params}.

    make                  # builds ./{prog} with $(CC) and libm only
    ./{prog} 10 > run.csv # simulate to t = 10, CSV: t,<states>,<outputs>
    ./{prog} -p {p_example} 10 > run.csv   # another parameter value (repeatable)

API (`sd_sim.h`): `sd_sim_init(&sim, memory, sizeof memory, NULL)`, `sd_sim_step(&sim)`,
`sd_sim_x(&sim, i)`, `sd_sim_y(&sim, i)`, `sd_sim_x_name(i)`, `sd_sim_fail(&sim)`; parameters:
`sd_sim_p_defaults(p)`, `sd_sim_p_index(name)`, `sd_sim_init_p(&sim, memory, sizeof memory, NULL, p)`
(the initial state follows the parameters; for S: {recompute}); no heap allocation anywhere: the integrator's memory is the caller's
(`static double memory[SD_SIM_MEMORY / sizeof(double)]`, or `sd_sim_size()` bytes allocated).
States (index: name): {states}. Outputs: {outputs}. Parameters: {p_names}.
"""


#: Subspace iterations with which a dominant split's exported bases are refined for other
#: parameter values at initialisation (``sd_refine_split``).
REFINE_ITERATIONS = 50


def export_plan(system: System, options: RunOptions, split: str | Split | None = None) -> Plan:
    """The plan an export bakes (the C bundle's and the FMU's).

    ``split`` if given; by default (``None`` or ``"auto"``) the analysis's choice for the
    method and step (:func:`~symdae.analysis.choice.recommended_split`), the one
    :func:`symdae.simulate` runs by default, among every split the artefact can run: the
    splits that follow the solution up to :data:`~symdae.codegen.functions.TRACK_NX_MAX`
    states (the generated partial Jacobians), the constant ones at any size. ``S = 0`` for a
    classical method. What the artefact does with parameters set at initialisation is
    :func:`recomputed_parameters`'s.

    Raises
    ------
    MethodError
        When the baked step is predicted unstable (``h > h_max`` of the linear prediction: on
        the analysis's samples for its choice, at ``t0`` for a given split): the artefact
        would diverge, so nothing is exported.  Above :data:`~symdae.spectra.DENSE_EIG_MAX`
        states there is no prediction (:func:`~symdae.simulate.with_prediction`): the step is
        exported unchecked, with a warning.
    SplitError
        For a split that follows the solution above ``TRACK_NX_MAX`` states.
    """
    m = options.method
    auto = split is None or (isinstance(split, str) and split == "auto")
    if not m.exponential:
        sp, auto = make_split(system, "none"), False
    elif auto:
        sp = recommended_split(system, m, options.step, exclude=() if system.n_x <= TRACK_NX_MAX else FOLLOWING)
    else:
        sp = make_split(system, split)
    plan = with_prediction(make_plan(system, sp, options))
    h_max = plan.h_max_hint
    if h_max is None and system.n_x > DENSE_EIG_MAX:
        log.warning("%s: %d states, above the %d of the dense stability prediction: the baked step h = %g is exported "
                    "without a stability check", system.name, system.n_x, DENSE_EIG_MAX, plan.h)
    if h_max is not None and plan.h > h_max:
        where = "on the analysis's samples" if auto else "at t0"
        raise MethodError(f"export of {system.name}: the baked step h = {plan.h:g} is above the predicted stable step "
                          f"h_max = {h_max:.3g} of {m.name} with split '{plan.split.name}' (linear stability {where}), so "
                          f"the exported run would diverge: export with {option('step', float(f'{h_max:.2g}'))} or smaller"
                          + ("" if auto else f", or with {option('split', 'auto')} (the analysis's choice)"))
    return plan


def recomputed_parameters(plan: Plan) -> tuple[tuple[int, ...], str]:
    """Which parameters an artefact of ``plan`` refuses to change, and what it does with the others.

    Returns ``(fixed, how)``: the indices of the parameters whose values ``S`` was computed
    for and the artefact cannot compute it again (``sd_sim_init_p`` refuses other values of
    them, naming the parameter, so that a stale ``S`` never runs), and a sentence for the
    README and the FMU's variables:

    * ``S = 0`` (a classical method, the split ``none``): nothing depends on them;
    * the declared split: ``S(p)`` is recomputed, with its phi-function coefficients, in C;
    * ``relinearised``: ``S`` is the reduced Jacobian at the current state, formed in C at
      every update from the parameters in use;
    * ``dominant``: its bases converge from the exported ones to the dominant subspace at
      the parameters in use (``sd_refine_split``, :data:`REFINE_ITERATIONS` subspace
      iterations at initialisation when the parameters differ from the exported ones);
    * any other constant split holds ``J(t0, x0)`` at the exported values: every parameter
      that ``J`` there depends on is fixed (symbolically: one that the partial Jacobians
      depend on, or one that moves ``x0`` or the outputs where the partials depend on the
      states or outputs).
    """
    split, system = plan.split, plan.system
    if split.tracking is not None:
        how = ("the split follows the solution: S is formed in C from the partial Jacobians at the parameters in use"
               if split.tracking.kind is SplitKind.RELINEARISED else
               "the dominant split's bases are refined in C for the parameters in use")
        return (), how
    if split.name == "declared":
        return (), "the declared S(p) and its phi-function coefficients are recomputed in C for the parameters in use"
    if not np.any(split.constant_S):
        return (), "S = 0: nothing depends on the parameters"
    p = system.p_sym
    partials = ca.vertcat(*[ca.vec(j) for j in system.equations.partials_sym])
    moves = ca.vertcat(system.equations.x0_sym, system.equations.coupled[1])
    state_dependent = bool(ca.depends_on(partials, ca.vertcat(system.equations.x_sym, system.equations.y_sym)))
    fixed = tuple(k for k in range(p.numel())
                  if ca.depends_on(partials, p[k]) or (state_dependent and ca.depends_on(moves, p[k])))
    return fixed, (f"split '{split.name}' holds J(t0, x0) at the exported parameter values: the parameters it depends on "
                   "are fixed (other values are refused at initialisation)")


def c_sources(plan: Plan) -> dict[str, str]:
    """The C sources of the deployment API for a plan: model functions, stepper, ``sd_sim``,
    the parameter functions and the baked coefficients (``sd_data.h``, ``sd_data.c``);
    shared by the C bundle and the FMU (:mod:`symdae.export.fmu.package`).

    Raises
    ------
    SplitError
        For a split that follows the solution above ``TRACK_NX_MAX`` states (the generated
        partial Jacobians it needs exist up to that size).
    """
    system = plan.system
    if plan.split.tracking is not None and system.n_x > TRACK_NX_MAX:
        raise SplitError(f"export: split '{plan.split.name}' follows the solution, which the compiled stepper does up to "
                         f"{TRACK_NX_MAX} states ({system.name} has {system.n_x}): export with {option('split')}: declared, "
                         "full, block, column or structural")
    files = model_sources(system, model_functions(system, plan.structure))
    files |= stepper_sources()
    files |= stepper_sources(SIM_FILES)
    comment = {
        "model": system.name,
        "method": plan.method.name,
        "step": repr(plan.h),
        "split": plan.split.name,
        "parameters": ", ".join(f"{k}={v!r}" for k, v in system.parameters.items()),
    }
    lay = block_layout(plan.split.constant_S, plan.split.blocks())
    tab = pack_method(plan.method)
    files[f"{system.name}_params.c"], sizes = parameter_functions(plan, lay)
    recompute = recomputed_parameters(plan)  # symbolic dependency tests: once per export
    files["sd_data.h"] = _data_header(plan, lay, tab, sizes, len(recompute[0]))
    files["sd_data.c"] = baked_source(plan, lay, comment, tab, recompute)
    return files


def unit_flags(plan: Plan) -> dict[str, tuple[str, ...]]:
    """The optimisation flags of the generated model units of :func:`c_sources`, as the compiled
    backend's build chooses them (:func:`~symdae.codegen.cc.optimisation` of each unit's size:
    ``-O1 -fno-thread-jumps`` from 8000 instructions, so that the FMU's binary of a large model
    compiles in the time the compiled backend's does; the other files get ``-O3``)."""
    units = model_units(plan.system.name, model_functions(plan.system, plan.structure).all())
    return {unit.file: optimisation(unit.instructions) for unit in units}


def export_bundle(plan: Plan, t_end: float = 10.0) -> dict[str, str]:
    """All files of the deployment bundle for a plan (method, step and split baked).

    Raises
    ------
    SplitError
        For a split that follows the solution (the bundle bakes a constant ``S``).
    """
    system = plan.system
    name = system.name
    prog = f"{name}_sim"
    files = c_sources(plan)
    params = ", ".join(f"{k}={v!r}" for k, v in system.parameters.items())
    files["main.c"] = _MAIN.format(prog=prog, t_end=repr(float(t_end)))
    c_files = sorted(n for n in files if n.endswith(".c"))
    files["Makefile"] = _MAKEFILE.format(name=name, prog=prog, sources=" ".join(c_files))
    files["README.md"] = _README.format(
        name=name, version=__version__, casadi=ca.__version__, source=Path(system.source).name, method=plan.method.name,
        h=plan.h, split=plan.split.name, params=params, prog=prog, recompute=recomputed_parameters(plan)[1],
        p_example=next((f"{k}={v!r}" for k, v in system.parameters.items()), "NAME=VALUE"),
        p_names=", ".join(system.parameters) or "none",
        states=", ".join(f"{i}: {n}" for i, n in enumerate(system.x_names)),
        outputs=", ".join(f"{i}: {n}" for i, n in enumerate(system.y_names)) or "none",
    )
    files["manifest.json"] = json.dumps({
        "model": name,
        "source": Path(system.source).name,
        "method": plan.method.name,
        "step": plan.h,
        "split": plan.split.name,
        "n_x": system.n_x,
        "n_y": system.n_y,
        "x_names": list(system.x_names),
        "y_names": list(system.y_names),
        "parameters": dict(system.parameters),
        "casadi_version": ca.__version__,
        "symdae_version": __version__,
        "files": sorted(files),
    }, indent=2, sort_keys=True) + "\n"
    return files


def write_bundle(files: dict[str, str], out: str | Path) -> Path:
    """Write bundle files into a folder (created if needed)."""
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (d / name).write_text(text, encoding="utf-8")
    return d


def parameter_functions(plan: Plan, lay: BlockLayout) -> tuple[str, dict[str, int]]:
    """``<model>_params.c``: ``sd_params_x0(p) -> x0`` and ``sd_params_S(p)``, the entries of
    the dense blocks of ``S`` in the order of ``blk_S``, generated by CasADi; and their
    work sizes.  For the declared split ``S(p)`` is the model's (so ``sd_sim_init_p``
    recomputes it and its coefficients); any other constant split exports its matrix.

    Raises
    ------
    CodegenError
        If an entry of the declared ``S`` that depends on the parameters lies outside the
        dense blocks found at the exported values (it is zero there), so the bundle's
        block layout could not hold it for other values.
    """
    system = plan.system
    S = system.equations.S_sym if plan.split.name == "declared" else ca.SX(ca.DM(plan.split.constant_S))
    blocks, k = [], 0
    for m in lay.blk_size:
        blocks.append([int(i) for i in lay.blk_idx[k:k + m]])
        k += m
    owner = {i: b for b, idx in enumerate(blocks) for i in idx}
    rows, cols = S.sparsity().get_triplet()
    for r, c, nz in zip(rows, cols, S.nonzeros(), strict=True):
        if not nz.is_zero() and (r not in owner or owner.get(c) != owner[r]):
            raise CodegenError(f"export: entry S[{system.x_names[r]}, {system.x_names[c]}] of the declared split is zero at the "
                               "exported parameter values, so the bundle could not change it; export with values where it is not")
    entries = [S[i, j] for idx in blocks for i in idx for j in idx]
    fns = [ca.Function("sd_params_x0", [system.p_sym], [system.equations.x0_sym]),
           ca.Function("sd_params_S", [system.p_sym], [ca.vertcat(*entries) if entries else ca.SX(0, 1)])]
    cg = ca.CodeGenerator(f"{system.name}_params.c", CASADI_OPTIONS)
    for fn in fns:
        cg.add(fn)
    sizes = {"ARG": max(fn.sz_arg() for fn in fns), "RES": max(fn.sz_res() for fn in fns),
             "IW": max(fn.sz_iw() for fn in fns), "W": max(fn.sz_w() for fn in fns)}
    return cg.dump(), sizes


def _data_header(plan: Plan, lay: BlockLayout, tab: TableauData, sizes: Mapping[str, int], n_fixed: int) -> str:
    """``sd_data.h``: the sizes of the bundle's blocks and parameter functions, the number of
    fixed parameters (:func:`recomputed_parameters`), the refinement of a dominant split, and the
    dimensions ``SD_DIM_*`` of its integrator (``SD_SIM_MEMORY`` of sd_sim.h)."""
    mmax = int(max(lay.blk_size, default=1))
    return f"""/* Generated by symdae: sizes of the bundle's coefficients and parameter functions, and the
 * dimensions of its integrator (sd_sim.h: SD_SIM_MEMORY; sd_stepper.h: sd_dims). */
#ifndef SD_DATA_H
#define SD_DATA_H

#define SD_NS {tab.ns}
#define SD_BLK_NN {lay.sum_mm}
#define SD_BLK_MMAX {mmax}
#define SD_PARAMS_SZ_ARG {max(sizes['ARG'], 1)}
#define SD_PARAMS_SZ_RES {max(sizes['RES'], 1)}
#define SD_PARAMS_SZ_IW {sizes['IW']}
#define SD_PARAMS_SZ_W {sizes['W']}
#define SD_NFIXED_P {n_fixed}
#define SD_REFINE_ITERATIONS {REFINE_ITERATIONS}

#define SD_DIM_nx SD_NX
#define SD_DIM_ny SD_NY
#define SD_DIM_nu SD_NU
#define SD_DIM_nrows SD_NROWS
#define SD_DIM_nloop SD_NLOOP
#define SD_DIM_nlu SD_NLU
#define SD_DIM_nloopn SD_NLOOPN
#define SD_DIM_sz_arg SD_SZ_ARG
#define SD_DIM_sz_res SD_SZ_RES
#define SD_DIM_sz_iw SD_SZ_IW
#define SD_DIM_sz_w SD_SZ_W
#define SD_DIM_ns SD_NS
#define SD_DIM_nentry {tab.n_entry}
#define SD_DIM_nc {len(tab.c)}
#define SD_DIM_pmax {tab.pmax}
#define SD_DIM_blk_nn SD_BLK_NN
#define SD_DIM_blk_m SD_BLK_MMAX
#define SD_DIM_nmod 0
#define SD_DIM_track {int(plan.split.tracking is not None)}
#define SD_DIM_nslot 1

#endif
"""


def _initialisers(mirror: type, values: Mapping[str, str]) -> str:
    """Designated initialisers of a struct in the field order of its ctypes ``mirror``
    (:mod:`symdae.runtime.binding`)."""
    fields = [name for name, _ in mirror._fields_]
    if sorted(fields) != sorted(values):
        raise CodegenError(f"internal error: {mirror.__name__} fields {fields} and the export's values {sorted(values)} differ")
    return ",\n".join(f"    .{name} = {values[name]}" for name in fields)


def baked_source(plan: Plan, lay: BlockLayout, comment: Mapping[str, str], tab: TableauData,
                 recompute: tuple[tuple[int, ...], str]) -> str:
    """``sd_data.c``: the baked coefficients of one method and step (``sd_the_set``, dense
    coefficient matrices computed once in Python by :mod:`symdae.methods`, in the layout of
    ``sd_set_coefficients``), the method (``sd_the_method``: its terms, for the coefficients
    of another ``S``, and the zero-S group's scalars), the split's blocks, the solver settings,
    the default parameter values and the initial outputs.  The structs are written with
    designated initialisers named after the fields of the ctypes mirrors of
    :mod:`symdae.runtime.binding`, so the C structs, the mirrors and the bundle share one
    field list.  ``recompute``: :func:`recomputed_parameters` of ``plan`` (the fixed parameters
    and how ``S`` follows the others)."""
    ns = tab.ns
    if lay.dense:
        cf = plan.coefficients
        zero = lay.zero_state
    else:
        # S = 0: only the zero-S group's scalars, phi_k(0), from a 1 x 1 zero matrix, not the
        # n_x x n_x matrices of plan.coefficients (7.2 GiB each for the 31 000-state chain of
        # benchmarks/large_model_stack.py).
        cf = plan.method.coefficients(np.zeros((1, 1)))
        zero = None if lay.zero_state is None else 0
    if zero is None:
        az, bz = np.zeros((ns, ns)), np.zeros(ns)
    else:
        az, bz, _ = zero_group_coefficients(ns, cf, zero)
    arrays = {"c": plan.method.c, "az": az, "bz": bz, "blk_S": lay.blk_S}
    body = "\n".join(f"static const double sd_{k}[] = {c_doubles(v)};" for k, v in arrays.items())
    tableau = _initialisers(SdTableau, {
        "ns": str(ns), "nc": str(len(tab.c)), "pmax": str(tab.pmax), "nerr": str(tab.nerr), "c": "sd_tab_c",
        "start": "sd_tab_start", "w": "sd_tab_w", "k": "sd_tab_k", "ic": "sd_tab_ic",
    })
    method = _initialisers(SdMethod, {
        "tab": "&sd_the_tableau", "c": "sd_c", "az": "sd_az", "bz": "sd_bz",
        "dz": "0 /* sd_sim (fixed steps) does not estimate the error */", "nsol": str(plan.method.solution_stages),
    })
    tr = plan.split.tracking
    tracked = {"scale": None, "V0": None, "W0": None} if tr is None else {"scale": tr.scale, "V0": tr.V0, "W0": tr.W0}
    body += "".join(f"\nstatic const double sd_{k}[] = {c_doubles(np.ravel(v))};" for k, v in tracked.items() if v is not None)
    split = _initialisers(SdSplit, {
        "kind": f"SD_SPLIT_{SplitKind.CONSTANT.name if tr is None else tr.kind.name}", "nblk": str(len(lay.blk_size)),
        "blk_size": "sd_blk_size", "blk_idx": "sd_blk_idx",
        "blk_S": "sd_blk_S", "modal": "0 /* every block of S keeps dense coefficients in an export */",
        "update_every": str(0 if tr is None else tr.update_every), "rank": str(0 if tr is None else tr.rank),
        "iterations": str(0 if tr is None else tr.iterations),
        **{k: "0" if v is None else f"sd_{k}" for k, v in tracked.items()},
    })
    fixed, how = recompute
    options = _initialisers(SdOptions, {
        "newton_tol": repr(plan.newton_tol), "newton_max": str(int(plan.newton_max_iter)),
        "init_tol": repr(plan.newton_tol), "init_max": str(int(plan.newton_max_iter)), "blowup_factor": repr(BLOWUP_FACTOR),
    })
    head = "\n".join(f" * {k}: {v}" for k, v in comment.items())
    return f"""/* Generated by symdae: method coefficients (computed once in Python by symdae.methods),
 * solver settings, default parameters and initial outputs.
{head}
 */
#include "sd_sim.h"

const double sd_default_p[] = {c_doubles(plan.system.p_values)};
/* Parameters fixed at these values (sd_sim_init_p refuses others): {how}. */
const int sd_fixed_p[] = {c_ints(fixed)};
static const int sd_blk_size[] = {c_ints(lay.blk_size)};
static const int sd_blk_idx[] = {c_ints(lay.blk_idx)};
{body}

/* The coefficients of h S for the step h, per dense block its entries E_i, E_end, A_ij, B_i, D_i. */
const double sd_h = {float(plan.h)!r};
const double sd_the_set[] = {c_doubles(baked_set(ns, lay, cf))};

static const double sd_tab_c[] = {c_doubles(tab.c)};
static const int sd_tab_start[] = {c_ints(tab.start)};
static const double sd_tab_w[] = {c_doubles(tab.w)};
static const int sd_tab_k[] = {c_ints(tab.k)};
static const int sd_tab_ic[] = {c_ints(tab.ic)};

static const sd_tableau sd_the_tableau = {{
{tableau}
}};

const sd_method sd_the_method = {{
{method}
}};

const sd_split sd_the_split = {{
{split}
}};

const sd_options sd_the_options = {{
{options}
}};

const double sd_t0 = {float(plan.t0)!r};
const double sd_default_y0[] = {c_doubles(plan.y0)};
const double sd_default_u[] = {c_doubles(plan.system.u_defaults)};
"""
