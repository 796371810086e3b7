<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="c_dahlquist"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0004}"
  description="der(x) = -k x + u by forward Euler (the Reference FMU Dahlquist with an input)"
  generationTool="hand-written C (tests/c_fmu/c_dahlquist.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="c_dahlquist" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous"
                    initial="exact" description="the state"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed"
                    description="the decay rate"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"
                    description="an input added to the derivative"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/></Outputs>
    <InitialUnknowns/>
  </ModelStructure>
</fmiModelDescription>
