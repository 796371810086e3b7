<?xml version="1.0" encoding="UTF-8"?>
<!-- c_steps (tests/c_fmu/c_steps.c): Real, Integer and Boolean inputs copied to outputs and
     summed over the steps, so what a master applied at each step is visible. -->
<fmiModelDescription fmiVersion="2.0" modelName="c_steps"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0007}"
  description="inputs copied to outputs and summed over the steps"
  generationTool="hand-written C (tests/c_fmu/c_steps.c)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="c_steps" canHandleVariableCommunicationStepSize="false"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="ud" valueReference="1" causality="input" variability="discrete"><Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="k" valueReference="0" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="b" valueReference="0" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="y_u" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="y_ud" valueReference="3" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="int_u" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="int_ud" valueReference="5" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="y_k" valueReference="1" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="sum_k" valueReference="2" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="n_b" valueReference="3" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="y_b" valueReference="1" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="1"/>
      <Unknown index="6" dependencies="2"/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies="3"/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies="4"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="1"/>
      <Unknown index="6" dependencies="2"/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies="3"/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
