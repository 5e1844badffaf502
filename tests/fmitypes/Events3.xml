<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Events3" instantiationToken="{e7e475-0000-4000-8000-000000000003}"
    description="A time event every period seconds, handled in Event Mode (tests/fmitypes)" generationTool="tests/fmitypes (C)">
  <CoSimulation modelIdentifier="Events3" canHandleVariableCommunicationStepSize="true" hasEventMode="true"
                mightReturnEarlyFromDoStep="true"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="period" valueReference="1" causality="parameter" variability="fixed" start="0.25" unit="s"/>
    <Int32 name="stop_after" valueReference="2" causality="parameter" variability="fixed" start="0"
           description="terminateSimulation once count reaches it (0: never)"/>
    <Boolean name="early" valueReference="3" causality="parameter" variability="fixed" start="false"
           description="return early at an event inside a step (when earlyReturnAllowed)"/>
    <Float64 name="x" valueReference="10" causality="output" unit="s" description="time"/>
    <Int32 name="count" valueReference="11" causality="output" variability="discrete" description="events handled in Event Mode"/>
    <Int32 name="internal" valueReference="12" causality="output" variability="discrete" description="events the FMU handled itself"/>
    <Int32 name="updates" valueReference="13" causality="output" variability="discrete" description="fmi3UpdateDiscreteStates calls"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="10"/>
    <Output valueReference="11"/>
    <Output valueReference="12"/>
    <Output valueReference="13"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="13"/>
  </ModelStructure>
</fmiModelDescription>
