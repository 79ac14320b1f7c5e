<?xml version="1.0" encoding="UTF-8"?>
<!--
  The FMI 2.0 contract of the well unit (hbsfrac-well), by hand; src/instance.rs holds the same
  table (the test xml_matches_the_table compares them). Change the GUID (also in
  src/instance.rs) whenever the interface changes.

  Volumes and rates here are real ones (m^3, m^3/s); formation_rate_per_metre divides by the
  formation thickness for the 2D DEM unit, whose rates are per metre. Pressures are gauge,
  relative to the formation's initial pore pressure (the DEM's p0).
-->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="hbsfrac_well"
  guid="{5c0f3f38-6a0e-4d49-9a43-2b8f0d7c6e11}"
  description="Wellbore from the surface pump to the bottom hole: wellbore storage (compressibility of the fluid column), Darcy-Weisbach friction (Churchill's factor), hydrostatic head"
  copyright="hbsfrac developers"
  version="0.1.0"
  license="MIT OR Apache-2.0"
  generationTool="hbsfrac-well (hand-written modelDescription.xml)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="hbsfrac_well"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m3"><BaseUnit m="3"/></Unit>
    <Unit name="m3/s"><BaseUnit m="3" s="-1"/></Unit>
    <Unit name="m2/s"><BaseUnit m="2" s="-1"/></Unit>
    <Unit name="m3/Pa"><BaseUnit kg="-1" m="4" s="2"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="Pa.s"><BaseUnit kg="1" m="-1" s="-1"/></Unit>
    <Unit name="Pa.s/m3"><BaseUnit kg="1" m="-4" s="-1"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Calls that return fmi2Error: illegal call sequence, bad arguments"/>
    <Category name="logStatusWarning" description="Calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Status queries that return fmi2Discard (a status this unit does not give)"/>
    <Category name="logCalls" description="Steps and initialisation, with sub-step counts"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="1e-3"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="pump_rate" valueReference="1" causality="input" variability="continuous"
      description="Rate the surface pump delivers into the well (negative: flow back)">
      <Real unit="m3/s" min="-1" max="1" start="0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="bottomhole_pressure" valueReference="2" causality="input" variability="continuous"
      description="Pressure at the bottom hole (the DEM unit's injection_pressure); its value at the end of initialisation sets the column at rest">
      <Real unit="Pa" min="-1e6" max="1e9" start="0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="surface_pressure" valueReference="10" causality="output" variability="continuous"
      description="Pressure at the pump (the storage node)">
      <Real unit="Pa"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="formation_rate" valueReference="11" causality="output" variability="continuous"
      description="Rate from the bottom hole into the formation: bottomhole_pressure = surface_pressure + hydrostatic_head - friction_loss(formation_rate)">
      <Real unit="m3/s"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="formation_rate_per_metre" valueReference="12" causality="output" variability="continuous"
      description="formation_rate / formation_thickness: the 2D DEM unit's injection_rate">
      <Real unit="m2/s"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="friction_loss" valueReference="13" causality="output" variability="continuous"
      description="Friction pressure loss from the pump to the bottom hole at formation_rate">
      <Real unit="Pa"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="pumped_volume" valueReference="15" causality="output" variability="continuous"
      description="Volume pumped in since the start">
      <Real unit="m3"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="delivered_volume" valueReference="16" causality="output" variability="continuous"
      description="Volume delivered into the formation since the start (the integral of formation_rate over the steps)">
      <Real unit="m3"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="stored_volume" valueReference="17" causality="output" variability="continuous"
      description="Change of the wellbore's fluid content (storage) since the start: pumped_volume = stored_volume + delivered_volume">
      <Real unit="m3"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="hydrostatic_head" valueReference="14" causality="calculatedParameter" variability="fixed"
      description="fluid_density * g * true_vertical_depth">
      <Real unit="Pa"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="wellbore_storage" valueReference="18" causality="calculatedParameter" variability="fixed"
      description="Wellbore storage coefficient: bore volume / fluid_bulk_modulus">
      <Real unit="m3/Pa"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="laminar_resistance" valueReference="19" causality="calculatedParameter" variability="fixed"
      description="Hagen-Poiseuille line resistance 128*mu*L/(pi*D^4): friction loss per unit rate in laminar flow">
      <Real unit="Pa.s/m3"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="well_length" valueReference="100" causality="parameter" variability="fixed" initial="exact"
      description="Measured length of the flow path from the pump to the bottom hole">
      <Real unit="m" min="1e-3" max="2e4" start="1"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="true_vertical_depth" valueReference="101" causality="parameter" variability="fixed" initial="exact"
      description="True vertical depth of the bottom hole below the pump (at most well_length)">
      <Real unit="m" min="0" max="2e4" start="1"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="inner_diameter" valueReference="102" causality="parameter" variability="fixed" initial="exact"
      description="Inner diameter of the tubing">
      <Real unit="m" min="1e-5" max="2" start="8e-4"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="roughness" valueReference="103" causality="parameter" variability="fixed" initial="exact"
      description="Absolute wall roughness (at most 5 % of inner_diameter)">
      <Real unit="m" min="0" max="0.1" start="1.5e-6"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="fluid_density" valueReference="104" causality="parameter" variability="fixed" initial="exact"
      description="Density of the injected fluid">
      <Real unit="kg/m3" min="1" max="1e4" start="1000"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="fluid_viscosity" valueReference="105" causality="parameter" variability="fixed" initial="exact"
      description="Dynamic viscosity of the injected fluid">
      <Real unit="Pa.s" min="1e-6" max="1e3" start="1e-3"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="fluid_bulk_modulus" valueReference="106" causality="parameter" variability="fixed" initial="exact"
      description="Effective bulk modulus of the column (fluid, lowered by a compliant casing)">
      <Real unit="Pa" min="1e5" max="1e11" start="2.2e9"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="formation_thickness" valueReference="107" causality="parameter" variability="fixed" initial="exact"
      description="Thickness of the formation the 2D DEM's per-metre rates refer to">
      <Real unit="m" min="1e-4" max="1e3" start="0.01"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies="2"/>
      <Unknown index="5" dependencies="2"/>
      <Unknown index="6" dependencies="2"/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
