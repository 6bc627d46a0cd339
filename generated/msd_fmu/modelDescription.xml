<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="msd"
  guid="{a556dc3b-e2b7-4b50-a78b-1e2e1b3ffc31}"
  description="mass-spring-damper m x'' + c x' + k x = F(t) with the force F as an external input"
  generationTool="symdae 0.1.0 (CasADi 3.8.2): hochost4, h = 0.01, split declared"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="msd"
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
      <File name="msd_model.c"/>
      <File name="msd_params.c"/>
      <File name="msd_table.c"/>
      <File name="sd_data.c"/>
      <File name="sd_fmi2.c"/>
      <File name="sd_fmu_data.c"/>
      <File name="sd_phi.c"/>
      <File name="sd_sim.c"/>
      <File name="sd_stepper.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="N"/>
    <Unit name="m"/>
    <Unit name="m/s"/>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: solver failures (as symdae's SolverError), misuse of the FMI API"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="mass.x" valueReference="0" description="position of the mass" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="mass.v" valueReference="1" description="velocity of the mass" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="mass.pos" valueReference="2" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="mass.vel" valueReference="3" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="spring.Fs" valueReference="4" description="spring and damper force on the mass" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="F" valueReference="5" description="external force on the mass" causality="input" variability="continuous">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="c" valueReference="6" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.4"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="k" valueReference="7" causality="parameter" variability="fixed" initial="exact">
      <Real start="4.0"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="m" valueReference="8" causality="parameter" variability="fixed" initial="exact">
      <Real start="1.0"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="x0" valueReference="9" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="5"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
