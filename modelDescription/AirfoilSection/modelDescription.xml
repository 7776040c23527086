<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="AirfoilSection"
  guid="{76ff9fbf-0d8d-44e7-b7b0-4f948f8ea21c}"
  description="2-DOF typical airfoil section in plunge and twist (Laxman and Venkatesan, J. Aircraft 44(4), 2007, DOI 10.2514/1.24587, Eq. 24), with optional viscous structural damping; the structural companion of the DynamicStall FMU"
  author="DynamicStall FMU developers"
  version="0.1.0"
  generationTool="DynamicStall (Rust)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <ModelExchange
    modelIdentifier="AirfoilSection"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>
  <CoSimulation
    modelIdentifier="AirfoilSection"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="true"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m"><BaseUnit kg="1" m="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit rad="1" s="-1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit rad="1" s="-2"/>
      <DisplayUnit name="deg/s2" factor="57.29577951308232"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="events"/>
    <Category name="logStatusWarning" description="calls that returned fmi2Warning"/>
    <Category name="logStatusDiscard" description="calls that returned fmi2Discard"/>
    <Category name="logStatusError" description="calls that returned fmi2Error"/>
    <Category name="logStatusFatal" description="calls that returned fmi2Fatal"/>
    <Category name="logStatusPending" description="calls that returned fmi2Pending"/>
    <Category name="logAll" description="every call and its arguments"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.00314"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="lift" valueReference="1" causality="input" variability="continuous"
      description="aerodynamic lift per span L, positive up (it pushes h, positive down, negatively: Eq. 24)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="moment" valueReference="2" causality="input" variability="continuous"
      description="aerodynamic moment per span M about the elastic axis, nose up positive">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="plunge" valueReference="10" causality="output" variability="continuous"
      description="plunge h of the elastic axis, positive down">
      <Real unit="m" nominal="0.01"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="plunge_velocity" valueReference="11" causality="output" variability="continuous"
      description="plunge velocity dh/dt, positive down">
      <Real unit="m/s" derivative="3" nominal="0.1"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="plunge_acceleration" valueReference="12" causality="output" variability="continuous"
      description="plunge acceleration d2h/dt2 from Eq. 24 with the current lift and moment">
      <Real unit="m/s2" derivative="4"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="twist" valueReference="13" causality="output" variability="continuous"
      description="elastic twist phi about the elastic axis, nose up positive">
      <Real unit="rad" nominal="0.01" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="twist_rate" valueReference="14" causality="output" variability="continuous"
      description="twist rate d(phi)/dt">
      <Real unit="rad/s" derivative="6" nominal="0.1" displayUnit="deg/s"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="twist_acceleration" valueReference="15" causality="output" variability="continuous"
      description="twist acceleration d2(phi)/dt2 from Eq. 24 with the current lift and moment">
      <Real unit="rad/s2" derivative="7" displayUnit="deg/s2"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="mass" valueReference="100" causality="parameter" variability="fixed"
      description="mass per span m (Laxman and Venkatesan 2007, Section III.B)">
      <Real unit="kg" start="7.95"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="inertia" valueReference="101" causality="parameter" variability="fixed"
      description="mass moment of inertia per span I_phi about the elastic axis (Section III.B)">
      <Real unit="kg.m2" start="0.115"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="plunge_stiffness" valueReference="102" causality="parameter" variability="fixed"
      description="plunge spring K_h (Section III.B)">
      <Real unit="N/m" start="4396.0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="twist_stiffness" valueReference="103" causality="parameter" variability="fixed"
      description="torsion spring K_phi (Section III.B)">
      <Real unit="N.m/rad" start="734.2"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="plunge_damping" valueReference="104" causality="parameter" variability="tunable"
      description="viscous plunge damping c_h (not in the paper: 0); negative values give a growing response">
      <Real unit="N.s/m" start="0"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="twist_damping" valueReference="105" causality="parameter" variability="tunable"
      description="viscous twist damping c_phi (not in the paper: 0); negative values give a growing response">
      <Real unit="N.m.s/rad" start="0"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="semichord" valueReference="106" causality="parameter" variability="fixed"
      description="semichord b, the length cg_offset is measured in (Section III.B)">
      <Real unit="m" start="0.209"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="cg_offset" valueReference="107" causality="parameter" variability="fixed"
      description="centre of mass aft of the elastic axis, as a fraction of the chord 2b: S_phi = mass cg_offset 2b">
      <Real unit="1" start="0"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="plunge_start" valueReference="110" causality="parameter" variability="fixed"
      description="initial plunge h(0)">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="plunge_velocity_start" valueReference="111" causality="parameter" variability="fixed"
      description="initial plunge velocity dh/dt(0)">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="twist_start" valueReference="112" causality="parameter" variability="fixed"
      description="initial twist phi(0)">
      <Real unit="rad" displayUnit="deg" start="0"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="twist_rate_start" valueReference="113" causality="parameter" variability="fixed"
      description="initial twist rate d(phi)/dt(0)">
      <Real unit="rad/s" displayUnit="deg/s" start="0"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="max_step" valueReference="120" causality="parameter" variability="fixed"
      description="largest interval of one exact (matrix-exponential) propagation; longer communication steps are split into equal substeps. The propagation is exact for polynomial inputs, so this changes results only at round-off level">
      <Real unit="s" start="0.00314"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="static_unbalance" valueReference="130" causality="calculatedParameter" variability="fixed"
      description="S_phi = mass cg_offset 2 semichord, the inertial coupling of Eq. 24">
      <Real unit="kg.m"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="substeps" valueReference="300" causality="local" variability="discrete" initial="calculated"
      description="number of exact propagations taken in the last fmi2DoStep">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="3"/>
      <Unknown index="4" dependencies="4"/>
      <Unknown index="5" dependencies="1 2 3 4 6 7"/>
      <Unknown index="6" dependencies="6"/>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="1 2 3 4 6 7"/>
    </Outputs>
    <Derivatives>
      <Unknown index="4" dependencies="4"/>
      <Unknown index="5" dependencies="1 2 3 4 6 7"/>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="1 2 3 4 6 7"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="22"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
