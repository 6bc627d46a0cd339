"""Translation units: the model functions split into C files that compile in parallel (issue 15)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from symdae.codegen.build import MANIFEST, build_library, content_hash, library_sources
from symdae.codegen.cc import CFLAGS, DEFAULT_OPT, OPTIMISATION, compile_shared, optimisation
from symdae.codegen.functions import model_functions
from symdae.codegen.units import model_units
from symdae.errors import BuildError
from symdae.model.loader import load
from symdae.runtime import compiled
from symdae.runtime.plan import RunOptions, make_plan
from symdae.splits import make_split
from symdae.structure import output_structure

ROTOR = "models/rotor.toml"
HEAT = "models/heat.py"
#: A unit size larger than any test model: everything in one unit (the build before the split).
ONE_UNIT = 10**12

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")


def _functions(path: str):
    system = load(path)
    return system, model_functions(system, output_structure(system)).all()


def test_units_pack_functions_in_order_by_size():
    _, fns = _functions(ROTOR)
    sizes = [int(f.n_instructions()) for f in fns]
    assert len(fns) == 6 and max(sizes) > 1000
    assert [u.file for u in model_units("rotor", fns, ONE_UNIT)] == ["rotor_model.c"]
    single = model_units("rotor", fns, 0)
    assert [u.file for u in single] == ["rotor_model.c", *(f"rotor_model_{k}.c" for k in range(1, 6))]
    assert [u.functions for u in single] == [(f,) for f in fns]
    limit = max(sizes)
    packed = model_units("rotor", fns, limit)
    assert [f for u in packed for f in u.functions] == list(fns)
    assert all(u.instructions <= limit for u in packed)
    # Greedy: no unit could have taken the first function of the next one.
    for a, b in zip(packed, packed[1:]):
        assert a.instructions + int(b.functions[0].n_instructions()) > limit


def test_every_unit_is_its_own_object_and_keeps_the_table_names(tmp_path):
    system, fns = _functions(ROTOR)
    build = build_library(system, root=tmp_path, unit_instructions=0)
    names = {p.name for p in build.folder.iterdir()}
    c_files = {n for n in names if n.endswith(".c")}
    units = {f"rotor_model{'' if k == 0 else f'_{k}'}.c" for k in range(len(fns))}
    assert units <= c_files and {"rotor_table.c", "sd_stepper.c", "sd_phi.c"} <= c_files
    assert {n for n in names if n.endswith(".o")} == {n[:-2] + ".o" for n in c_files}
    manifest = json.loads((build.folder / MANIFEST).read_text())
    assert set(manifest["unit_cflags"]) == c_files
    assert sorted(fn for u in manifest["units"].values() for fn in u["functions"]) == sorted(f.name() for f in fns)
    # Each exported model function is defined in exactly one unit.
    for fn in fns:
        defining = [n for n in units if f"int {fn.name()}(const casadi_real** arg" in (build.folder / n).read_text()]
        assert len(defining) == 1, fn.name()


@pytest.mark.parametrize("path, h, until", [(ROTOR, 1e-3, 1.0), (HEAT, 1e-3, 0.5)])
def test_split_build_integrates_bit_identically_to_one_unit(tmp_path, path, h, until):
    """The reference is a build of the same sources with every function in one unit (the layout before the split)."""
    system = load(path)
    plan = make_plan(system, make_split(system, "declared"), RunOptions("heerk4", h, until))
    split = build_library(system, plan.structure, root=tmp_path, unit_instructions=0)
    whole = build_library(system, plan.structure, root=tmp_path, unit_instructions=ONE_UNIT)
    assert split.folder != whole.folder
    assert len(split.manifest["units"]) == len(model_functions(system, plan.structure).all()) > 1
    assert len(whole.manifest["units"]) == 1
    a = compiled.run(plan, None, split)
    b = compiled.run(plan, None, whole)
    assert a.x.shape[0] > 100
    assert np.array_equal(a.t, b.t) and np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)


def test_failing_unit_is_named_with_the_compiler_message(tmp_path):
    good, bad = tmp_path / "good.c", tmp_path / "broken_unit.c"
    good.write_text("int good(void) { return 1; }\n")
    bad.write_text("int broken(void) { return undeclared_name; }\n")
    with pytest.raises(BuildError) as info:
        compile_shared([good, bad], tmp_path / "lib.so", "model 'demo'")
    message = str(info.value).splitlines()[0]
    assert "broken_unit.c" in message and "model 'demo'" in message and "good.c" not in message
    assert "undeclared_name" in info.value.stderr
    assert (tmp_path / "good.o").is_file() and not (tmp_path / "lib.so").exists()


def test_failing_unit_of_a_model_build_names_model_and_file(tmp_path, monkeypatch):
    """A compiler that fails on one generated unit only (the real cc for every other file)."""
    wrapper = tmp_path / "cc-fails-on-unit-2"
    wrapper.write_text('#!/bin/sh\nfor a in "$@"; do case "$a" in *rotor_model_2.c) '
                       'echo "rotor_model_2.c:1: error: injected failure" >&2; exit 1;; esac; done\nexec cc "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", str(wrapper))
    with pytest.raises(BuildError) as info:
        build_library(load(ROTOR), root=tmp_path / "gen", unit_instructions=0)
    first = str(info.value).splitlines()[0]
    assert "rotor_model_2.c" in first and "building rotor" in first
    assert "injected failure" in info.value.stderr
    assert [p for p in (tmp_path / "gen").iterdir() if not p.name.startswith(".")] == []


def test_optimisation_flags_follow_unit_size_and_enter_the_hash():
    assert optimisation(0) == DEFAULT_OPT
    levels = [optimisation(least) for least, _ in OPTIMISATION]
    assert levels == [flags for _, flags in OPTIMISATION]
    sources = library_sources(load(ROTOR))
    assert set(sources.unit_flags) == {n for n in sources.files if n.endswith(".c")}
    assert all(sources.unit_flags[f] == optimisation(u["instructions"]) for f, u in sources.units.items())
    files, flags = sources.files, sources.unit_flags
    other = {**flags, "rotor_model.c": ("-O1",) if flags["rotor_model.c"] != ("-O1",) else ("-O2",)}
    assert content_hash(files, "cc 1", CFLAGS, flags) != content_hash(files, "cc 1", CFLAGS, other)


def test_small_models_stay_one_unit():
    for path in (ROTOR, "models/water_tanks.toml", "models/msd.toml"):
        system = load(path)
        assert list(library_sources(system).units) == [f"{system.name}_model.c"], path
