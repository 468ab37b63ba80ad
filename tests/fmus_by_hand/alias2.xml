<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Alias" guid="{6d0c5e6a-17a1-4d39-9a3e-0000000000a2}"
  generationTool="OpenModelica-like, hand-written (tests/fmus_by_hand)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="alias" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="resistor.n.v" valueReference="0" causality="local"><Real/></ScalarVariable>
    <ScalarVariable name="capacitor.p.v" valueReference="0" causality="local"><Real/></ScalarVariable>
    <ScalarVariable name="uOut" valueReference="0" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="R" valueReference="2" causality="parameter" variability="fixed"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="resistor.R" valueReference="2" causality="calculatedParameter" variability="fixed"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="1"/>
      <Unknown index="5" dependencies="1"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
