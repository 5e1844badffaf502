<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Strings2" guid="{57r1n65-0000-4000-8000-000000000002}"
    description="String variables and an Enumeration in FMI 2.0 (tests/fmitypes)" generationTool="tests/fmitypes (C)"
    variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Strings2" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration><Item name="on" value="1"/><Item name="off" value="2"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="label" valueReference="1" causality="parameter" variability="fixed"><String start="hi"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="2" causality="parameter" variability="fixed"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="u_s" valueReference="3" causality="input" variability="discrete"><String start=""/></ScalarVariable>
    <ScalarVariable name="y_s" valueReference="4" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
    <ScalarVariable name="n" valueReference="5" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="m" valueReference="6" causality="output" variability="discrete" initial="calculated"><Enumeration declaredType="Mode"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="7" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="3"/>
      <Unknown index="5" dependencies="3"/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
