<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Counter" guid="{6d0c5e6a-17a1-4d39-9a3e-0000000000c2}"
  generationTool="Hopsan-like, hand-written (tests/fmus_by_hand)">
  <CoSimulation modelIdentifier="counter" canHandleVariableCommunicationStepSize="false"/>
  <DefaultExperiment startTime="20" stepSize="0.1" tolerance="1e-05"/>
  <ModelVariables>
    <ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="t" valueReference="1" causality="output"><Real unit="s"/></ScalarVariable>
    <ScalarVariable name="elapsed" valueReference="2" causality="output"><Real unit="s"/></ScalarVariable>
    <ScalarVariable name="tolerance" valueReference="3" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
