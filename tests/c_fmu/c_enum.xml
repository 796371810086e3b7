<?xml version="1.0" encoding="UTF-8"?>
<!-- c_enum (tests/c_fmu/c_enum.c): Enumeration variables of a TypeDefinitions SimpleType,
     beside an Integer and a Real. -->
<fmiModelDescription fmiVersion="2.0" modelName="c_enum"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0006}"
  description="An Enumeration input, output and parameter (type Mode), an Integer and a Real"
  generationTool="hand-written C (tests/c_fmu/c_enum.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="c_enum" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="Mode" description="the operating mode">
      <Enumeration>
        <Item name="Idle" value="1" description="stopped"/>
        <Item name="Run" value="2" description="running"/>
        <Item name="Fault" value="7" description="failed"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"
                    description="a Real input"><Real start="0"/></ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"
                    initial="calculated"
                    description="u + 0.5 mode_out + 0.25 n_in"><Real/></ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="n_in" valueReference="0" causality="input" variability="discrete"
                    description="an Integer input"><Integer start="0"/></ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="n_out" valueReference="1" causality="output" variability="discrete"
                    initial="calculated"
                    description="2 n_in + mode_in (its item's value)"><Integer/></ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="mode_in" valueReference="2" causality="input" variability="discrete"
                    description="an Enumeration input"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="mode_out" valueReference="3" causality="output" variability="discrete"
                    initial="calculated"
                    description="Mode[(idx(start_mode) + idx(mode_in) + steps) mod 3]"><Enumeration declaredType="Mode"/></ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="start_mode" valueReference="4" causality="parameter"
                    variability="fixed" initial="exact"
                    description="the mode before any step"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1 3 5"/>
      <Unknown index="4" dependencies="3 5"/>
      <Unknown index="6" dependencies="5"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 3 5 7"/>
      <Unknown index="4" dependencies="3 5"/>
      <Unknown index="6" dependencies="5 7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
