<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Scheduled3" instantiationToken="{5c4ed-0000-4000-8000-000000000003}"
    description="Offers only Scheduled Execution (tests/fmitypes)" generationTool="tests/fmitypes">
  <ScheduledExecution modelIdentifier="Scheduled3"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="y" valueReference="1" causality="output"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <InitialUnknown valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
