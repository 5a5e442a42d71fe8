<routes>
  <vType id="car" length="5" sigma="0.5"/>
  <vType id="bike" vClass="bicycle" length="1.6" maxSpeed="5.5"/>
  <flow id="eb" type="car" begin="0" end="600" vehsPerHour="700" departLane="best" departSpeed="max"><route edges="W_J1 J1_J2 J2_J3 J3_E"/></flow>
  <flow id="wb" type="car" begin="0" end="600" vehsPerHour="700" departLane="best" departSpeed="max"><route edges="E_J3 J3_J2 J2_J1 J1_W"/></flow>
  <flow id="ns" type="car" begin="0" end="600" vehsPerHour="200" departSpeed="max"><route edges="N1_J1 J1_S1"/></flow>
  <flow id="bk" type="bike" begin="0" end="600" vehsPerHour="60"><route edges="W_J1 J1_J2 J2_J3 J3_E"/></flow>
</routes>
