<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="c_strings3"
  instantiationToken="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0035}"
  description="label = prefix:text_in@k, code = checksum(text_in): c_strings' Strings, FMI 3.0"
  generationTool="hand-written C (tests/c_fmu/c_strings3.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="c_strings3" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"
             description="simulation time"/>
    <String name="prefix" valueReference="1" causality="parameter" variability="fixed"
            description="the label's prefix"><Start value="p3"/></String>
    <String name="text_in" valueReference="2" causality="input" variability="discrete"
            description="the text the label echoes"><Start value="none"/></String>
    <String name="label" valueReference="3" causality="output" variability="discrete"
            description="prefix:text_in@k"/>
    <Int32 name="code" valueReference="4" causality="output" variability="discrete"
           description="checksum of text_in (FNV-1a, low 31 bits)"/>
    <Int32 name="steps" valueReference="5" causality="output" variability="discrete"
           description="the steps done"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3"/>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
  </ModelStructure>
</fmiModelDescription>
