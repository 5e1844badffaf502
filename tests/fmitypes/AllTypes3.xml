<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="AllTypes3" instantiationToken="{a11-7ype5-0000-4000-8000-000000000003}"
    description="A parameter, an input and an output of every FMI 3.0 scalar type, and a Float64 array output (tests/fmitypes)"
    generationTool="tests/fmitypes (C)">
  <CoSimulation modelIdentifier="AllTypes3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="m"><BaseUnit m="1"/></Unit></UnitDefinitions>
  <TypeDefinitions>
    <EnumerationType name="Mode"><Item name="slow" value="1"/><Item name="medium" value="2"/><Item name="fast" value="3"/></EnumerationType>
  </TypeDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float32 name="p_Float32" valueReference="100" causality="parameter" variability="fixed" start="1.5"/>
    <Float64 name="p_Float64" valueReference="101" causality="parameter" variability="fixed" unit="m" start="2.5"/>
    <Int8 name="p_Int8" valueReference="102" causality="parameter" variability="fixed" start="-100"/>
    <UInt8 name="p_UInt8" valueReference="103" causality="parameter" variability="fixed" max="250" start="200"/>
    <Int16 name="p_Int16" valueReference="104" causality="parameter" variability="fixed" start="-30000"/>
    <UInt16 name="p_UInt16" valueReference="105" causality="parameter" variability="fixed" start="60000"/>
    <Int32 name="p_Int32" valueReference="106" causality="parameter" variability="fixed" start="-2000000000"/>
    <UInt32 name="p_UInt32" valueReference="107" causality="parameter" variability="fixed" start="3000000000"/>
    <Int64 name="p_Int64" valueReference="108" causality="parameter" variability="fixed" start="-9000000000000000000"/>
    <UInt64 name="p_UInt64" valueReference="109" causality="parameter" variability="fixed" start="18000000000000000000"/>
    <Boolean name="p_Boolean" valueReference="110" causality="parameter" variability="fixed" start="true"/>
    <Enumeration name="p_Enumeration" valueReference="111" causality="parameter" variability="fixed" declaredType="Mode" start="2"/>
    <String name="p_String" valueReference="112" causality="parameter" variability="fixed"><Start value="ab"/></String>
    <Binary name="p_Binary" valueReference="113" causality="parameter" variability="fixed"><Start value="0a0b"/></Binary>
    <Float32 name="u_Float32" valueReference="200" causality="input" unit="m" start="0"/>
    <Float64 name="u_Float64" valueReference="201" causality="input" unit="m" start="0"/>
    <Int8 name="u_Int8" valueReference="202" causality="input" variability="discrete" start="0"/>
    <UInt8 name="u_UInt8" valueReference="203" causality="input" variability="discrete" start="0"/>
    <Int16 name="u_Int16" valueReference="204" causality="input" variability="discrete" start="0"/>
    <UInt16 name="u_UInt16" valueReference="205" causality="input" variability="discrete" start="0"/>
    <Int32 name="u_Int32" valueReference="206" causality="input" variability="discrete" start="0"/>
    <UInt32 name="u_UInt32" valueReference="207" causality="input" variability="discrete" start="0"/>
    <Int64 name="u_Int64" valueReference="208" causality="input" variability="discrete" start="0"/>
    <UInt64 name="u_UInt64" valueReference="209" causality="input" variability="discrete" start="0"/>
    <Boolean name="u_Boolean" valueReference="210" causality="input" variability="discrete" start="false"/>
    <Enumeration name="u_Enumeration" valueReference="211" causality="input" variability="discrete" declaredType="Mode" start="1"/>
    <String name="u_String" valueReference="212" causality="input" variability="discrete"><Start value=""/></String>
    <Binary name="u_Binary" valueReference="213" causality="input" variability="discrete"><Start value=""/></Binary>
    <Float32 name="y_Float32" valueReference="300" causality="output" unit="m"/>
    <Float64 name="y_Float64" valueReference="301" causality="output" unit="m"/>
    <Int8 name="y_Int8" valueReference="302" causality="output" variability="discrete"/>
    <UInt8 name="y_UInt8" valueReference="303" causality="output" variability="discrete"/>
    <Int16 name="y_Int16" valueReference="304" causality="output" variability="discrete"/>
    <UInt16 name="y_UInt16" valueReference="305" causality="output" variability="discrete"/>
    <Int32 name="y_Int32" valueReference="306" causality="output" variability="discrete"/>
    <UInt32 name="y_UInt32" valueReference="307" causality="output" variability="discrete"/>
    <Int64 name="y_Int64" valueReference="308" causality="output" variability="discrete"/>
    <UInt64 name="y_UInt64" valueReference="309" causality="output" variability="discrete"/>
    <Boolean name="y_Boolean" valueReference="310" causality="output" variability="discrete"/>
    <Enumeration name="y_Enumeration" valueReference="311" causality="output" variability="discrete" declaredType="Mode"/>
    <String name="y_String" valueReference="312" causality="output" variability="discrete"/>
    <Binary name="y_Binary" valueReference="313" causality="output" variability="discrete"/>
    <Float64 name="y_array" valueReference="400" causality="output" description="(u_Float64, 2 u_Float64, 3 u_Float64)"><Dimension start="3"/></Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="300"/>
    <Output valueReference="301"/>
    <Output valueReference="302"/>
    <Output valueReference="303"/>
    <Output valueReference="304"/>
    <Output valueReference="305"/>
    <Output valueReference="306"/>
    <Output valueReference="307"/>
    <Output valueReference="308"/>
    <Output valueReference="309"/>
    <Output valueReference="310"/>
    <Output valueReference="311"/>
    <Output valueReference="312"/>
    <Output valueReference="313"/>
    <Output valueReference="400"/>
    <InitialUnknown valueReference="300"/>
    <InitialUnknown valueReference="301"/>
    <InitialUnknown valueReference="302"/>
    <InitialUnknown valueReference="303"/>
    <InitialUnknown valueReference="304"/>
    <InitialUnknown valueReference="305"/>
    <InitialUnknown valueReference="306"/>
    <InitialUnknown valueReference="307"/>
    <InitialUnknown valueReference="308"/>
    <InitialUnknown valueReference="309"/>
    <InitialUnknown valueReference="310"/>
    <InitialUnknown valueReference="311"/>
    <InitialUnknown valueReference="312"/>
    <InitialUnknown valueReference="313"/>
    <InitialUnknown valueReference="400"/>
  </ModelStructure>
</fmiModelDescription>
