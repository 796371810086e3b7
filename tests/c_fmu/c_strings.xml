<?xml version="1.0" encoding="UTF-8"?>
<!-- c_strings (tests/c_fmu/c_strings.c): String and Enumeration variables, as other
     exporters' FMUs have them. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="c_strings"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0025}"
  description="label = prefix:text_in@k (k: steps done), checksums of text_in and label, an Enumeration phase = 1 + k % 3"
  author="orthoglide-cosim tests"
  version="0.1.0"
  license="MIT"
  generationTool="hand-written C (tests/c_fmu/c_strings.c)"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="c_strings"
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

  <TypeDefinitions>
    <SimpleType name="Phase">
      <Enumeration>
        <Item name="a" value="1"/>
        <Item name="b" value="2"/>
        <Item name="c" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: a refused call"/>
    <Category name="logAll" description="Instantiation, initialisation, termination, reset and release"/>
  </LogCategories>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous"
                    initial="calculated" description="the time at the end of the last step">
      <Real/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete"
                    initial="calculated" description="the steps done so far (k)">
      <Integer/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="code" valueReference="1" causality="output" variability="discrete"
                    initial="calculated" description="checksum of text_in (FNV-1a, low 31 bits)">
      <Integer/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="label_code" valueReference="2" causality="output"
                    variability="discrete" initial="calculated"
                    description="checksum of label (FNV-1a, low 31 bits)">
      <Integer/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="phase" valueReference="3" causality="output" variability="discrete"
                    initial="calculated" description="1 + k % 3">
      <Enumeration declaredType="Phase"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="prefix" valueReference="0" causality="parameter" variability="fixed"
                    initial="exact" description="the label's prefix">
      <String start="p"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="text_in" valueReference="1" causality="input" variability="discrete"
                    description="the text the label echoes">
      <String start="none"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="label" valueReference="2" causality="output" variability="discrete"
                    initial="calculated" description="prefix:text_in@k">
      <String/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies="7"/>
      <Unknown index="4" dependencies="7"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="8" dependencies="7"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies="7"/>
      <Unknown index="4" dependencies="6 7"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="8" dependencies="6 7"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
