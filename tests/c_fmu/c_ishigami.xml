<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="c_ishigami"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0003}"
  description="The Ishigami function of three parameters (a = 7, b = 0.1)"
  generationTool="hand-written C (tests/c_fmu/c_ishigami.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="c_ishigami" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="x1" valueReference="0" causality="parameter" variability="fixed"
                    description="first input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="x2" valueReference="1" causality="parameter" variability="fixed"
                    description="second input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="x3" valueReference="2" causality="parameter" variability="fixed"
                    description="third input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output" variability="continuous"
                    initial="calculated" description="the Ishigami function"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="4"/></Outputs>
    <InitialUnknowns><Unknown index="4"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
