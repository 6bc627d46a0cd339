"""The binding of the C runtime (symdae/runtime/binding.py) checks a library at load, field by
field and constant by constant (issue 21, item 2).

Each check is made to fail on a patched copy of the C sources in tmp_path: two fields of the
same type swapped in a struct Python builds (the sizes agree, so a size check would pass), a
field added, a constant changed. The generated model table uses designated initialisers, so
swapping fields of a struct only C reads (``sd_phase.jac``/``solve``) changes nothing.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from symdae.codegen.build import LIBRARY, Build, compile_shared, library_sources
from symdae.errors import BindingError, FailureKind
from symdae.model.loader import load
from symdae.runtime import binding, compiled
from symdae.runtime.plan import RunOptions, make_plan
from symdae.simulate import simulate
from symdae.splits import make_split
from symdae.structure import structure_of

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")

ROTOR = "models/rotor.toml"


def _library(tmp_path: Path, system, *patches: tuple[str, str, str]) -> Path:
    """The model library of ``system`` built in ``tmp_path`` from its sources, patched
    (``(file, old, new)``: ``old`` must occur in it)."""
    sources = library_sources(system, structure_of(system))
    files = dict(sources.files)
    for name, old, new in patches:
        assert old in files[name], old
        files[name] = files[name].replace(old, new)
    folder = tmp_path / "lib"
    folder.mkdir(parents=True)
    for name, text in files.items():
        (folder / name).write_text(text)
    compile_shared(sorted(folder / n for n in sources.unit_flags), folder / LIBRARY, system.name, unit_flags=sources.unit_flags)
    return folder / LIBRARY


@pytest.fixture(scope="module")
def tanks():
    return load("models/water_tanks.toml")


def test_a_library_loads_and_exports_its_constants(tanks, tmp_path: Path) -> None:
    lib = binding.load(_library(tmp_path, tanks))
    assert lib.model is not None
    for name in ("SD_OK", "SD_MORE", "SD_NSLOT_MAX", "SD_RANK_MAX", "SD_PHI_PMAX", "SD_PHI_WORK_MATRICES", *binding.FAILURE_NAMES):
        assert name in lib.constants, name
    assert lib.failure_kind(lib.constants["SD_FAIL_NEWTON"]) is FailureKind.NEWTON
    with pytest.raises(BindingError, match="unknown failure code 12345"):
        lib.failure_kind(12345)


@pytest.mark.parametrize(("struct", "a", "b"), [
    ("sd_options", "double newton_tol;", "double init_tol;"),
    ("sd_split", "const int* blk_size;", "const int* blk_idx;"),
    ("sd_fail", "double time;", "double value;"),
])
def test_swapped_fields_of_the_same_type_fail_at_load_naming_the_field(tanks, tmp_path: Path, struct: str, a: str,
                                                                         b: str) -> None:
    text = (Path(binding.__file__).parent / "c" / "sd_stepper.h").read_text()
    end = text.index(f"}} {struct};")
    block = text[text.rindex("typedef struct {", 0, end):end]
    assert a in block and b in block, (struct, block)
    swapped = block.replace(a, "@A@").replace(b, a).replace("@A@", b)
    path = _library(tmp_path, tanks, ("sd_stepper.h", block, swapped))
    field = a.split()[-1].rstrip(";").lstrip("*")
    with pytest.raises(BindingError, match=rf"field {struct}\.{field} is at offset \d+ \(\d+ bytes\) in the C library but "
                                           rf"at offset \d+ \(\d+ bytes\) in its mirror") as exc:
        binding.load(path)
    assert str(path) in str(exc.value) and "symdae/runtime/binding.py" in str(exc.value)
    assert "c_types" not in str(exc.value)


def test_fields_added_or_missing_fail_at_load(tanks, tmp_path: Path) -> None:
    """A field added to a struct: its size differs (and, listed in the table, the field is named);
    a field of the mirror that the C table lacks is named too."""
    added = ("sd_stepper.h", "    double blowup_factor;", "    double blowup_factor;\n    double extra;")
    with pytest.raises(BindingError, match=r"the C struct sd_options has 48 bytes, its mirror SdOptions 40"):
        binding.load(_library(tmp_path / "a", tanks, added))
    listed = ("sd_stepper.c", "SD_FIELD_OF(sd_options, blowup_factor),", "SD_FIELD_OF(sd_options, blowup_factor), SD_FIELD_OF(sd_options, extra),")
    with pytest.raises(BindingError, match=r"sd_options\.extra of the C library is missing from its mirror SdOptions"):
        binding.load(_library(tmp_path / "b", tanks, added, listed))
    dropped = ("sd_stepper.c", "SD_FIELD_OF(sd_options, blowup_factor),", "")
    with pytest.raises(BindingError, match=r"sd_options\.blowup_factor of the mirror SdOptions .* is not in the C library"):
        binding.load(_library(tmp_path / "c", tanks, dropped))


def test_a_constant_python_declares_must_match(tanks, tmp_path: Path) -> None:
    path = _library(tmp_path, tanks, ("sd_stepper.h", "#define SD_SPLIT_DOMINANT 2", "#define SD_SPLIT_DOMINANT 5"))
    with pytest.raises(BindingError, match=r"constant SD_SPLIT_DOMINANT is 5 in the C library, 2 in symdae's Python"):
        binding.load(path)


def test_the_model_table_does_not_depend_on_the_field_order_of_sd_phase(tmp_path: Path) -> None:
    """sd_phase.jac and .solve swapped in the header: the generated table names its fields, so the
    rotor (an affine loop: both are set) runs exactly as with the unpatched library."""
    rotor = load(ROTOR)
    plan = make_plan(rotor, make_split(rotor, "declared"), RunOptions("heerk4", 1e-3, 0.05))
    header = (Path(binding.__file__).parent / "c" / "sd_stepper.h").read_text()
    old = "    sd_fn jac;       /* loop only: (g_L, dense column-major d g_L / d y_L) */\n    sd_fn solve;"
    assert old in header
    new = "    sd_fn solve;\n    sd_fn jac;       /* loop only: (g_L, dense column-major d g_L / d y_L) */"
    results = []
    for k, patches in enumerate(((), (("sd_stepper.h", old, new),))):
        path = _library(tmp_path / str(k), rotor, *patches)
        results.append(compiled.run(plan, None, Build(path.parent, path, {}, reused=False)))
    np.testing.assert_array_equal(results[0].x, results[1].x)
    np.testing.assert_array_equal(results[0].y, results[1].y)
    assert results[0].newton_iterations == results[1].newton_iterations


@pytest.mark.parametrize("split,rtol", [("declared", None), ("full", None), ("declared", 1e-6)])
def test_the_largest_state_magnitudes_kept_in_c_equal_those_of_the_stored_rows(split: str, rtol: float | None) -> None:
    """``sd_output.x_absmax`` (kept while storing rows, fixed and adaptive runs) is exactly
    ``max |x|`` per state over the stored grid, so the local error indicator relative to it
    (:meth:`~symdae.solution.Solution.relative_error_estimate`) is that of the stored rows."""
    s = load("models/rotor.toml")
    kw = {"rtol": rtol, "until": 0.3} if rtol else {"step": 1e-3, "until": 0.3, "every": 7}
    sol = simulate(s, method="heerk4", split=split, **kw)
    assert sol.x_absmax is not None
    assert np.array_equal(sol.x_absmax, np.abs(sol.x).max(axis=0))
