<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Counter" instantiationToken="{6d0c5e6a-17a1-4d39-9a3e-0000000000c3}"
  generationTool="Simulink-like, hand-written (tests/fmus_by_hand)">
  <CoSimulation modelIdentifier="counter" canHandleVariableCommunicationStepSize="false" fixedInternalStepSize="0.1"/>
  <DefaultExperiment startTime="20"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1000" causality="independent" variability="continuous"/>
    <Int32 name="steps" valueReference="0" causality="output" variability="discrete"/>
    <Float64 name="t" valueReference="1" causality="output" unit="s"/>
    <Float64 name="elapsed" valueReference="2" causality="output" unit="s"/>
    <Float64 name="tolerance" valueReference="3" causality="output"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <Output valueReference="2"/>
    <Output valueReference="3"/>
  </ModelStructure>
</fmiModelDescription>
