<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="c_scheduled3"
  instantiationToken="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0034}"
  description="a periodic task of 0.1 s offered for Scheduled Execution only (a clocked counter), FMI 3.0"
  generationTool="hand-written C (tests/c_fmu/c_scheduled3.c)" variableNamingConvention="flat">
  <ScheduledExecution modelIdentifier="c_scheduled3"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"
             description="simulation time"/>
    <Clock name="tick" valueReference="1" causality="input" variability="discrete"
           intervalVariability="constant" intervalDecimal="0.1" description="the task's clock"/>
    <Int32 name="count" valueReference="2" causality="output" variability="discrete"
           clocks="1" initial="exact" start="0" description="the ticks so far"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2"/>
  </ModelStructure>
</fmiModelDescription>
