<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="c_encoders"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0002}"
  description="Linear encoders of the three actuated joints, quantised at a resolution (C twin of the orthoglide Encoders component)"
  author="orthoglide-cosim tests"
  version="0.1.0"
  license="MIT"
  generationTool="hand-written C (tests/c_fmu/c_encoders.c)"
  variableNamingConvention="structured">

  <CoSimulation
    modelIdentifier="c_encoders"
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
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: a bad parameter, a non-finite input, a call in a state that does not allow it (always reported)"/>
    <Category name="logAll" description="Instantiation, initialisation, termination, reset and release"/>
  </LogCategories>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="q1" valueReference="0" causality="input" variability="continuous"
                    description="true joint position of leg 1 (slides along Z) [m]">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="q2" valueReference="1" causality="input" variability="continuous"
                    description="true joint position of leg 2 (slides along X) [m]">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="q3" valueReference="2" causality="input" variability="continuous"
                    description="true joint position of leg 3 (slides along Y) [m]">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="q1_m" valueReference="3" causality="output" variability="continuous"
                    initial="calculated"
                    description="measured joint position of leg 1 (slides along Z) [m]">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="q2_m" valueReference="4" causality="output" variability="continuous"
                    initial="calculated"
                    description="measured joint position of leg 2 (slides along X) [m]">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="q3_m" valueReference="5" causality="output" variability="continuous"
                    initial="calculated"
                    description="measured joint position of leg 3 (slides along Y) [m]">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="resolution" valueReference="6" causality="parameter" variability="fixed"
                    initial="exact"
                    description="encoder resolution: the reading is the count nearest the position times the resolution [m]">
      <Real unit="m" start="1e-05"/>
    </ScalarVariable>
  </ModelVariables>

  <!-- A sampler: an output changes only in fmi2DoStep (from the inputs set before it), never
       when an input is set at a communication point, so no output depends on an input
       directly (empty dependencies). In initialisation each output is computed from its
       joint's input and the resolution. -->
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="1 7"/>
      <Unknown index="5" dependencies="2 7"/>
      <Unknown index="6" dependencies="3 7"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
