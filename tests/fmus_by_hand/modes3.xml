<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Modes" instantiationToken="{6d0c5e6a-17a1-4d39-9a3e-000000000003}"
  generationTool="Simulink-like, hand-written (tests/fmus_by_hand)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="modes" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <EnumerationType name="DrivingMode">
      <Item name="Off" value="1" description="no drive"/>
      <Item name="Eco" value="2"/>
      <Item name="Sport" value="3"/>
    </EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1000" causality="independent" variability="continuous"/>
    <Enumeration name="Input.mode" valueReference="0" causality="input" variability="discrete" declaredType="DrivingMode" start="2"/>
    <Float64 name="x" valueReference="1" causality="input" start="1"/>
    <Enumeration name="modeOut" valueReference="2" causality="output" variability="discrete" declaredType="DrivingMode"/>
    <Float64 name="y" valueReference="3" causality="output"/>
    <Int32 name="labelLength" valueReference="4" causality="output" variability="discrete"/>
    <Int32 name="noteLength" valueReference="5" causality="output" variability="discrete"/>
    <Int8 name="a" valueReference="6" causality="input" variability="discrete" start="-100"/>
    <UInt8 name="b" valueReference="7" causality="input" variability="discrete" start="200"/>
    <Int16 name="c" valueReference="8" causality="input" variability="discrete" start="-30000"/>
    <UInt16 name="d" valueReference="9" causality="input" variability="discrete" start="60000"/>
    <Int32 name="e" valueReference="10" causality="input" variability="discrete" start="-2000000000"/>
    <UInt32 name="f" valueReference="11" causality="input" variability="discrete" start="4000000000"/>
    <Int64 name="g" valueReference="12" causality="input" variability="discrete" start="-4000000000000000"/>
    <UInt64 name="h" valueReference="13" causality="input" variability="discrete" start="9000000000000000"/>
    <Float32 name="r" valueReference="14" causality="input" start="0.5"/>
    <Float64 name="total" valueReference="15" causality="output"/>
    <Boolean name="boost" valueReference="17" causality="input" variability="discrete" start="false"/>
    <Enumeration name="level" valueReference="16" causality="parameter" variability="fixed" declaredType="DrivingMode" start="1"/>
    <String name="label" valueReference="100" causality="parameter" variability="fixed"><Start value="plain"/></String>
    <String name="note" valueReference="101" causality="input" variability="discrete"><Start value="none"/></String>
    <String name="message" valueReference="102" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="0"/>
    <Output valueReference="3" dependencies="0 1 17"/>
    <Output valueReference="4"/>
    <Output valueReference="5" dependencies="101"/>
    <Output valueReference="15" dependencies="6 7 8 9 10 11 12 13 14"/>
    <Output valueReference="102" dependencies="0"/>
  </ModelStructure>
</fmiModelDescription>
