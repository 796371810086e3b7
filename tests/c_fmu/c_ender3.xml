<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="c_ender3"
  instantiationToken="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0007}"
  description="x integrates 1 + u; the step reaching t_end ends the run (terminateSimulation), FMI 3.0"
  generationTool="hand-written C (tests/c_fmu/c_ender3.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="c_ender3" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="4" causality="independent" variability="continuous"
             description="simulation time"/>
    <Float64 name="x" valueReference="0" causality="output" variability="continuous"
             initial="exact" start="0" description="the integral of 1 + u"/>
    <Float64 name="steps" valueReference="1" causality="output" variability="continuous"
             initial="exact" start="0" description="the steps taken"/>
    <Float64 name="t_end" valueReference="2" causality="parameter" variability="fixed"
             start="1e300" description="the step reaching it ends the run"/>
    <Float64 name="u" valueReference="3" causality="input" variability="continuous" start="0"
             description="added to the integrand"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
