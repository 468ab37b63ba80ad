<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Modes" guid="{6d0c5e6a-17a1-4d39-9a3e-000000000002}"
  generationTool="Simulink-like, hand-written (tests/fmus_by_hand)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="modes" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="DrivingMode">
      <Enumeration>
        <Item name="Off" value="1" description="no drive"/>
        <Item name="Eco" value="2"/>
        <Item name="Sport" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="Input.mode" valueReference="0" causality="input" variability="discrete">
      <Enumeration declaredType="DrivingMode" start="2"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="input"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="modeOut" valueReference="2" causality="output" variability="discrete">
      <Enumeration declaredType="DrivingMode"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="labelLength" valueReference="4" causality="output" variability="discrete">
      <Integer/></ScalarVariable>
    <ScalarVariable name="noteLength" valueReference="5" causality="output" variability="discrete">
      <Integer/></ScalarVariable>
    <ScalarVariable name="boost" valueReference="17" causality="input" variability="discrete">
      <Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="level" valueReference="16" causality="parameter" variability="fixed">
      <Enumeration declaredType="DrivingMode" start="1"/></ScalarVariable>
    <ScalarVariable name="label" valueReference="100" causality="parameter" variability="fixed">
      <String start="plain"/></ScalarVariable>
    <ScalarVariable name="note" valueReference="101" causality="input" variability="discrete">
      <String start="none"/></ScalarVariable>
    <ScalarVariable name="message" valueReference="102" causality="output" variability="discrete">
      <String/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="1"/>
      <Unknown index="4" dependencies="1 2 7"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies="10"/>
      <Unknown index="11" dependencies="1"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
