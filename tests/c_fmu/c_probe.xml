<?xml version="1.0" encoding="UTF-8"?>
<!-- The template of the c_probe FMUs (tests/c_fmus.py): the modelName and modelIdentifier
     are those of the variant (c_probe, c_probe_reset_setup, c_probe_reset_exit); the guid is
     the same for all (it is compiled into tests/c_fmu/c_probe.c). -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="@ID@"
  guid="{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0003}"
  description="A test probe: y = gain*u + bias, the communication point and step size of the last step, and a sample clock that compares k*period with t + h exactly"
  author="orthoglide-cosim tests"
  version="0.1.0"
  license="MIT"
  generationTool="hand-written C (tests/c_fmu/c_probe.c)"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="@ID@"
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

  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: a refused call, a bad parameter, a non-finite input (always reported)"/>
    <Category name="logAll" description="Instantiation, initialisation, termination, reset and release"/>
  </LogCategories>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="gain" valueReference="0" causality="parameter" variability="fixed"
                    initial="exact" description="gain of y = gain*u + bias">
      <Real start="1.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="bias" valueReference="1" causality="parameter" variability="fixed"
                    initial="exact" description="bias of y = gain*u + bias">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="period" valueReference="2" causality="parameter" variability="fixed"
                    initial="exact" description="period of the internal sample clock [s]">
      <Real unit="s" start="0.1"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous"
                    description="the input">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="y" valueReference="4" causality="output" variability="continuous"
                    initial="calculated" description="gain*u + bias">
      <Real/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="t_seen" valueReference="5" causality="output" variability="continuous"
                    initial="calculated"
                    description="currentCommunicationPoint of the last fmi2DoStep (0 before any)">
      <Real/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="h_seen" valueReference="6" causality="output" variability="continuous"
                    initial="calculated"
                    description="communicationStepSize of the last fmi2DoStep (0 before any)">
      <Real/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="samples" valueReference="7" causality="output" variability="continuous"
                    initial="calculated"
                    description="number of times the sample clock fired so far">
      <Real/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="held" valueReference="8" causality="output" variability="continuous"
                    initial="calculated"
                    description="u at the last firing of the sample clock (0 before any)">
      <Real/>
    </ScalarVariable>
  </ModelVariables>

  <!-- y depends on u (it is computed from the inputs set before each step); in
       initialisation it is gain*u + bias. The other outputs depend on no input directly and
       are 0 at initialisation. -->
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="4"/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="1 2 4"/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
