<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="@ID@"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0006}"
  description="x integrates 1 + u; the step reaching t_end ends the run (fmi2Discard, fmi2Terminated)"
  generationTool="hand-written C (tests/c_fmu/c_ender.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="@ID@" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous"
                    initial="exact" description="the integral of 1 + u"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="1" causality="output" variability="continuous"
                    initial="exact" description="the steps taken"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="t_end" valueReference="2" causality="parameter" variability="fixed"
                    description="the step reaching it ends the run"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous"
                    description="added to the integrand"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/></Outputs>
  </ModelStructure>
</fmiModelDescription>
