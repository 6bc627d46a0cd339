"""How closely exported FMUs run in independent FMI importers agree with ``symdae simulate``.

For each case the FMU is exported (``symdae.export.write_fmu``), run by fmpy
(``fmpy.simulate_fmu``, communication step = a multiple of the internal step) and compared
with ``symdae simulate`` on the same method, internal step and split:

* ``rotor``: models/rotor.toml, heerk4, h = 1e-3, t = 0 .. 1, every state and output;
* ``rotor Ks = 3e5``: the same FMU with the start value Ks = 3e5 (no new export) against
  ``symdae simulate`` of the model loaded with Ks = 3e5;
* ``msd driven``: models/msd.toml, heerk4, h = 1e-2, t = 0 .. 5, F(t) = sin(3 t) + 0.5 held at
  its value at each communication point (0.05 = 5 internal steps), the reference being
  symdae runs restarted at each communication point with the input held.

* ``rotor default split``: ``symdae export models/rotor.toml --fmu --step 1e-2`` (the
  analysis's split, one that follows the solution), t = 0 .. 10, against ``symdae simulate``
  with its default split; and the same FMU with the start value Ks = 3e6: its relative RMS
  (thesis convention, Def. A.3.5, four lag angles; stacked beside it) against the independent
  reference ``benchmarks/data/rotor_reference_ks3e6.csv`` (issue 22's FMU target: <= 1e-5),
  with ``symdae simulate``'s own at Ks = 3e6 beside it.

The number is ``max over variables of max_t |fmu - symdae| / max_t |symdae|``.  A second
importer, OMSimulator (``pip install omsimulator``), is tried when it can be imported.  Its
PyPI package is a stub that downloads the binaries from build.openmodelica.org while it is
built, which fails without network access (as on the machine of the committed numbers), so
that branch follows OMSimulator's documented 2.x scripting API and has not been run here.

    python benchmarks/fmu_agreement.py        # prints a table, writes benchmarks/out/fmu_agreement.json
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from common import ROOT, machine, machine_line, markdown_table, write_json

from symdae.export import write_fmu
from symdae.export.bundle import export_plan
from symdae.metrics import rms_errors
from symdae.model.loader import load
from symdae.runtime.plan import RunOptions, make_plan
from symdae.simulate import resolve_split, simulate


def _fmu(folder: Path, model: str, method: str, h: float, until: float, name: str) -> Path:
    system = load(ROOT / model)
    options = RunOptions(method, h, until, force=True)
    plan = make_plan(system, resolve_split(system, options.method, "declared", h), options)
    return write_fmu(plan, folder / f"{name}.fmu", stop_time=until)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def rotor(fmpy, path: Path, start_values: dict[str, float]) -> dict:
    system = load(ROOT / "models/rotor.toml", **start_values)
    names = [*system.x_names, *system.y_names]
    res = fmpy.simulate_fmu(str(path), stop_time=1.0, output_interval=1e-3, output=names, start_values=start_values)
    sol = simulate(system, method="heerk4", step=1e-3, until=1.0, split="declared")
    case = "rotor" + "".join(f" {k} = {v:g}" for k, v in start_values.items())
    return {"case": case, "importer": f"fmpy {fmpy.__version__}", "points": len(res),
            "max_rel_diff": max(_rel(res[n], sol[n]) for n in names)}


def default_split(fmpy, folder: Path) -> list[dict]:
    """The rotor FMU with the default split at h = 1e-2: agreement at the exported Ks, accuracy at Ks = 3e6."""
    h, until, lags = 1e-2, 10.0, ["blades.phi1", "blades.phi2", "blades.phi3", "blades.phi4"]
    system = load(ROOT / "models/rotor.toml")
    plan = export_plan(system, RunOptions("heerk4", h, until))
    path = write_fmu(plan, folder / "rotor_default.fmu", stop_time=until)
    names = [*system.x_names, *system.y_names]
    res = fmpy.simulate_fmu(str(path), stop_time=until, output_interval=h, output=names)
    sol = simulate(system, method="heerk4", step=h, until=until)
    rows = [{"case": f"rotor default split ({plan.split.name}), h = 0.01, t = 0 .. 10", "importer": f"fmpy {fmpy.__version__}",
             "points": len(res), "max_rel_diff": max(_rel(res[n], sol[n]) for n in names)}]
    ref = np.loadtxt(ROOT / "benchmarks/data/rotor_reference_ks3e6.csv", delimiter=",", skiprows=1)[:, 1:]
    res6 = fmpy.simulate_fmu(str(path), stop_time=until, output_interval=h, output=lags, start_values={"Ks": 3e6})
    fmu_err = rms_errors(np.column_stack([res6[n] for n in lags]), ref)
    sol6 = simulate(load(ROOT / "models/rotor.toml", Ks=3e6), method="heerk4", step=h, until=until)
    sim_err = rms_errors(np.column_stack([sol6[n] for n in lags]), ref)
    sim6 = simulate(load(ROOT / "models/rotor.toml", Ks=3e6), method="heerk4", step=h, until=until, split=plan.split.name)
    rows.append({"case": "the same FMU, start value Ks = 3e6", "importer": f"fmpy {fmpy.__version__}", "points": len(res6),
                 "max_rel_diff": max(_rel(res6[n], sim6[n]) for n in lags),
                 "note": (f"vs simulate with split {plan.split.name} at Ks = 3e6; rel. RMS vs reference (thesis / stacked): "
                          f"FMU {fmu_err.thesis:.3g} / {fmu_err.stacked:.3g}, simulate default ({sol6.split}) "
                          f"{sim_err.thesis:.3g} / {sim_err.stacked:.3g}"),
                 "rms_thesis": fmu_err.thesis, "rms_stacked": fmu_err.stacked, "simulate_rms_thesis": sim_err.thesis})
    return rows


def msd(fmpy, folder: Path) -> dict:
    comm, h, until = 0.05, 1e-2, 5.0
    path = _fmu(folder, "models/msd.toml", "heerk4", h, until, "msd")
    points = np.round(np.arange(0.0, until + comm / 2, comm), 12)
    force = lambda t: np.sin(3.0 * t) + 0.5  # noqa: E731
    signal = np.array([(t, force(t)) for t in points], dtype=[("time", float), ("F", float)])
    res = fmpy.simulate_fmu(str(path), stop_time=until, output_interval=comm, input=signal, output=["mass.x", "mass.v"])
    system = load(ROOT / "models/msd.toml")
    sol = simulate(system, method="heerk4", step=h, until=comm, split="declared", inputs={"F": force(0.0)})
    rows = [sol.x[-1]]
    for t in points[1:-1]:
        sol = simulate(system, method="heerk4", step=h, until=float(t + comm), split="declared", start=sol, inputs={"F": force(t)})
        rows.append(sol.x[-1])
    fmu_x = np.column_stack([res["mass.x"], res["mass.v"]])[1:]
    return {"case": "msd driven", "importer": f"fmpy {fmpy.__version__}", "points": len(res),
            "max_rel_diff": _rel(fmu_x, np.array(rows))}


def omsimulator(folder: Path) -> dict:
    """OMSimulator, if it imports here (its PyPI package downloads its binaries when it is built)."""
    try:
        import OMSimulator  # noqa: F401
    except ImportError as exc:
        return {"case": "rotor", "importer": "OMSimulator", "points": 0, "max_rel_diff": None,
                "note": f"not importable: {exc}"}
    from OMSimulator import OMSimulator as Oms

    path = _fmu(folder, "models/rotor.toml", "heerk4", 1e-3, 1.0, "rotor_oms")
    oms = Oms()
    oms.newModel("m")
    oms.addSystem("m.root", oms.system_wc)
    oms.addSubModel("m.root.rotor", str(path))
    oms.setResultFile("m", str(folder / "oms.csv"))
    oms.setFixedStepSize("m.root", 1e-3)
    oms.setStopTime("m", 1.0)
    oms.instantiate("m")
    oms.initialize("m")
    oms.simulate("m")
    value, _ = oms.getReal("m.root.rotor.blades.phi1")
    oms.terminate("m")
    oms.delete("m")
    sol = simulate(load(ROOT / "models/rotor.toml"), method="heerk4", step=1e-3, until=1.0, split="declared")
    return {"case": "rotor", "importer": "OMSimulator", "points": 1,
            "max_rel_diff": abs(value - sol["blades.phi1"][-1]) / max(float(np.max(np.abs(sol["blades.phi1"]))), 1e-300)}


def main() -> None:
    import fmpy

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rotor_fmu = _fmu(folder, "models/rotor.toml", "heerk4", 1e-3, 1.0, "rotor")
        rows = [rotor(fmpy, rotor_fmu, {}), rotor(fmpy, rotor_fmu, {"Ks": 3e5}), *default_split(fmpy, folder),
                msd(fmpy, folder), omsimulator(folder)]
    print(markdown_table(["case", "importer", "points", "max rel diff vs symdae simulate", "note"],
                         [[r["case"], r["importer"], r["points"],
                           "-" if r["max_rel_diff"] is None else f"{r['max_rel_diff']:.3g}", r.get("note", "")] for r in rows]))
    info = machine()
    print(machine_line(info))
    out = write_json(ROOT / "benchmarks/out/fmu_agreement.json", {"machine": info, "rows": rows})
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
