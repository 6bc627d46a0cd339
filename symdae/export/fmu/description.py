"""``modelDescription.xml`` of an FMI 2.0 Co-Simulation FMU (FMI 2.0.4 standard, Section 2.2).

Variables are symdae's global names, with value references in the order the C wrapper
(``sd_fmi2.c``) uses: states, outputs, external inputs, parameters.

* states: ``causality="local"`` with their initial values as start values, settable
  before the end of initialisation: ``initial="exact"``, or ``"approx"`` where the
  initial value is an expression of parameters (it follows them until set); or
  ``causality="output"`` when the model declares them in ``[outputs]``;
* outputs ``y``: ``local`` or (declared) ``output``, ``initial="calculated"``;
* external inputs: ``causality="input"``, start value the input's default;
* parameters: ``causality="parameter"``, ``variability="fixed"`` (tunable at
  initialisation, not during the run); those the baked ``S`` depends on and the FMU cannot
  recompute it for (:func:`~symdae.export.bundle.recomputed_parameters`) say so in their
  description, and other values of them are refused at initialisation.

Output is deterministic; the GUID is a placeholder that :mod:`.package` replaces with one
derived from the content hash of all files.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import casadi as ca

from symdae.export.bundle import recomputed_parameters
from symdae.model.system import System
from symdae.runtime.plan import Plan
from symdae.version import __version__

#: Replaced by the content-derived GUID in :func:`symdae.export.fmu.package.fmu_files`.
GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


@dataclass(frozen=True)
class Variable:
    """One ``ScalarVariable``: name, value reference, causality, variability, initial, start, unit, description."""

    name: str
    vr: int
    causality: str
    variability: str = "continuous"
    initial: str | None = None
    start: float | None = None
    unit: str = ""
    description: str = ""

    def xml(self, index: int) -> str:
        attrs = f"name={quoteattr(self.name)} valueReference=\"{self.vr}\""
        if self.description:
            attrs += f" description={quoteattr(self.description)}"
        attrs += f" causality=\"{self.causality}\" variability=\"{self.variability}\""
        if self.initial:
            attrs += f" initial=\"{self.initial}\""
        real = ""
        if self.unit:
            real += f" unit={quoteattr(self.unit)}"
        if self.start is not None:
            real += f" start=\"{float(self.start)!r}\""
        return f"    <!-- {index} -->\n    <ScalarVariable {attrs}>\n      <Real{real}/>\n    </ScalarVariable>"


def variables(plan: Plan) -> tuple[Variable, ...]:
    """The FMU's variables in value-reference order (states, outputs, inputs, parameters)."""
    system = plan.system
    declared = {d.name: d for d in system.declared_outputs}
    out: list[Variable] = []
    for i, name in enumerate(system.x_names):
        d = declared.get(name)
        if d is not None:
            out.append(Variable(name, i, "output", initial="calculated", unit=d.unit, description=d.description))
        else:
            # An initial value that is an expression of parameters follows them: "approx".
            follows = bool(system.p_sym.numel()) and bool(ca.depends_on(system.equations.x0_sym[i], system.p_sym))
            out.append(Variable(name, i, "local", initial="approx" if follows else "exact", start=float(plan.x0[i])))
    for j, name in enumerate(system.y_names):
        d = declared.get(name)
        causality = "output" if d is not None else "local"
        out.append(Variable(name, system.n_x + j, causality, initial="calculated",
                            unit=d.unit if d else "", description=d.description if d else ""))
    base = system.n_x + system.n_y
    for k, inp in enumerate(system.inputs):
        out.append(Variable(inp.name, base + k, "input", start=inp.default, unit=inp.unit, description=inp.description))
    base += system.n_u
    fixed = set(recomputed_parameters(plan)[0])
    for k, (name, value) in enumerate(system.parameters.items()):
        note = (f"fixed: split '{plan.split.name}' holds S for this value (other values are refused at initialisation)"
                if k in fixed else "")
        out.append(Variable(name, base + k, "parameter", variability="fixed", initial="exact", start=value, description=note))
    return tuple(out)


def model_description(plan: Plan, identifier: str, stop_time: float, source_files: Sequence[str]) -> str:
    """The text of ``modelDescription.xml`` (with :data:`GUID_PLACEHOLDER` as the GUID)."""
    system: System = plan.system
    vs = variables(plan)
    units = sorted({v.unit for v in vs if v.unit})
    outputs = [k for k, v in enumerate(vs, start=1) if v.causality == "output"]
    unit_xml = ("  <UnitDefinitions>\n" + "".join(f"    <Unit name={quoteattr(u)}/>\n" for u in units)
                + "  </UnitDefinitions>\n") if units else ""
    files = "".join(f"      <File name={quoteattr(f)}/>\n" for f in source_files)
    unknowns = "".join(f"      <Unknown index=\"{k}\"/>\n" for k in outputs)
    structure = (f"    <Outputs>\n{unknowns}    </Outputs>\n    <InitialUnknowns>\n{unknowns}    </InitialUnknowns>\n"
                 if outputs else "")
    description = system.description or f"symdae model {system.name}"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName={quoteattr(system.name)}
  guid="{GUID_PLACEHOLDER}"
  description={quoteattr(description)}
  generationTool={quoteattr(f"symdae {__version__} (CasADi {ca.__version__}): {plan.method.name}, h = {plan.h!r}, split {plan.split.name}")}
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier={quoteattr(identifier)}
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
{files}    </SourceFiles>
  </CoSimulation>
{unit_xml}  <LogCategories>
    <Category name="logStatusError" description="errors: solver failures (as symdae's SolverError), misuse of the FMI API"/>
  </LogCategories>
  <DefaultExperiment startTime="{float(plan.t0)!r}" stopTime="{float(stop_time)!r}" stepSize="{float(plan.h)!r}"/>
  <ModelVariables>
{chr(10).join(v.xml(k) for k, v in enumerate(vs, start=1))}
  </ModelVariables>
  <ModelStructure>
{structure}  </ModelStructure>
</fmiModelDescription>
"""
