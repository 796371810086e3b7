<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="c_statespace3"
  instantiationToken="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0033}"
  description="der(x) = A x + B u + w e1, y = C x + D u by forward Euler (after the Reference FMU StateSpace), arrays and Binary variables, FMI 3.0"
  generationTool="hand-written C (tests/c_fmu/c_statespace3.c)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="c_statespace3" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"
             description="simulation time"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed"
            start="2" min="1" max="4" description="the number of states"/>
    <Float64 name="A" valueReference="2" causality="parameter" variability="fixed"
             start="-1 0.5 -0.25 -2" description="the state matrix">
      <Dimension valueReference="1"/>
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="B" valueReference="3" causality="parameter" variability="fixed"
             start="1 0 0 1" description="the input matrix">
      <Dimension valueReference="1"/>
      <Dimension start="2"/>
    </Float64>
    <Float64 name="C" valueReference="4" causality="parameter" variability="fixed"
             start="1 0 0 1 1 1" description="the output matrix">
      <Dimension start="3"/>
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="D" valueReference="5" causality="parameter" variability="fixed"
             start="0 0 0 0 0.5 -0.5" description="the feedthrough matrix">
      <Dimension start="3"/>
      <Dimension start="2"/>
    </Float64>
    <Float64 name="x0" valueReference="6" causality="parameter" variability="fixed"
             start="1 -1" description="the initial state">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="u" valueReference="7" causality="input" variability="continuous"
             start="0 0" description="the inputs">
      <Dimension start="2"/>
    </Float64>
    <Float64 name="y" valueReference="8" causality="output" variability="continuous"
             initial="calculated" description="the outputs">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="x" valueReference="13" causality="output" variability="continuous"
             initial="calculated" description="the state">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="xu" valueReference="14" causality="output" variability="continuous"
             initial="calculated" description="the outer product x u^T">
      <Dimension valueReference="1"/>
      <Dimension start="2"/>
    </Float64>
    <Float64 name="energy" valueReference="9" causality="output" variability="continuous"
             initial="calculated" description="x . x"/>
    <Float64 name="w" valueReference="10" causality="input" variability="continuous"
             start="0" description="a scalar input added to der(x)[1]"/>
    <Binary name="blob_out" valueReference="11" causality="output" variability="discrete"
            initial="calculated" description="an opaque output no master needs"/>
    <Binary name="blob_in" valueReference="12" causality="input" variability="discrete"
            description="an opaque input">
      <Start value="00"/>
    </Binary>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="8"/>
    <Output valueReference="13"/>
    <Output valueReference="14"/>
    <Output valueReference="9"/>
    <Output valueReference="11"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="13"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="11"/>
  </ModelStructure>
</fmiModelDescription>
