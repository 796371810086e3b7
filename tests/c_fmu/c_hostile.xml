<?xml version="1.0" encoding="UTF-8"?>
<!-- The c_hostile FMU (tests/c_fmu/c_hostile.c, built by tests/c_fmus.py). -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="c_hostile"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0005}"
  description="A test FMU that misbehaves in its step (spins, writes junk on its file descriptors) in the way and at the time its parameters say"
  author="orthoglide-cosim tests"
  version="0.1.0"
  license="MIT"
  generationTool="hand-written C (tests/c_fmu/c_hostile.c)"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="c_hostile"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: a refused call (always reported)"/>
    <Category name="logAll" description="Instantiation, initialisation, termination, reset and release"/>
  </LogCategories>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="fault" valueReference="0" causality="parameter" variability="fixed" initial="exact"
                    description="what the first step that ends at or after at does: 0 nothing, 1 spin (SIGTERM ignored), 2 junk on descriptors 3 to fd_max then spin, 3 junk then return">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="at" valueReference="1" causality="parameter" variability="fixed" initial="exact"
                    description="when the fault happens">
      <Real unit="s" start="0.5"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="fd_max" valueReference="2" causality="parameter" variability="fixed" initial="exact"
                    description="the highest file descriptor junk is written to">
      <Real start="64.0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous"
                    description="the input">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="y" valueReference="4" causality="output" variability="continuous" initial="calculated"
                    description="u, from the inputs set before the step">
      <Real/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="4"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="4"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
