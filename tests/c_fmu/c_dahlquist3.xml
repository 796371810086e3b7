<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="c_dahlquist3"
  instantiationToken="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0005}"
  description="der(x) = -k x + u by forward Euler (the Reference FMU Dahlquist with an input), FMI 3.0"
  generationTool="hand-written C (tests/c_fmu/c_dahlquist3.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="c_dahlquist3" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="4" causality="independent" variability="continuous"
             description="simulation time"/>
    <Float64 name="x" valueReference="0" causality="output" variability="continuous"
             initial="exact" start="1" description="the state"/>
    <Float64 name="k" valueReference="1" causality="parameter" variability="fixed" start="1"
             description="the decay rate"/>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" start="0"
             description="an input added to the derivative"/>
    <Float64 name="t_end" valueReference="3" causality="parameter" variability="fixed"
             start="1e300" description="a step ending past it asks to terminate"/>
    <Int32 name="steps" valueReference="5" causality="output" variability="discrete"
           initial="exact" start="0" description="the steps taken"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="5"/>
  </ModelStructure>
</fmiModelDescription>
