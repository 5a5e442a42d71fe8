<?xml version="1.0" encoding="UTF-8"?>
<!-- Demand "high" (DESIGN.md §6): 25 CVs per direction, Poisson arrivals at 1900 pc/h/ln over both
     lanes (rate 1.05556 veh/s per direction); cross streets 150 veh/h per approach. -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <!-- SUMO's default passenger car, minGap 2 m. -->
    <vType id="cv" vClass="passenger" carFollowModel="Krauss" sigma="0.5" accel="2.6" decel="4.5" length="5" minGap="2" color="0,0.6,1"/>
    <vType id="bg" vClass="passenger" carFollowModel="Krauss" sigma="0.5" accel="2.6" decel="4.5" length="5" minGap="2" color="0.7,0.7,0.7"/>
    <route id="r_eb" edges="W_J1 J1_J2 J2_J3 J3_E"/>
    <route id="r_wb" edges="E_J3 J3_J2 J2_J1 J1_W"/>
    <route id="r_ns1" edges="N1_J1 J1_S1"/>
    <route id="r_sn1" edges="S1_J1 J1_N1"/>
    <route id="r_ns2" edges="N2_J2 J2_S2"/>
    <route id="r_sn2" edges="S2_J2 J2_N2"/>
    <route id="r_ns3" edges="N3_J3 J3_S3"/>
    <route id="r_sn3" edges="S3_J3 J3_N3"/>
    <flow id="cv_eb" type="cv" route="r_eb" begin="0" number="25" period="exp(1.055556)" departLane="best" departSpeed="max"/>
    <flow id="cv_wb" type="cv" route="r_wb" begin="0" number="25" period="exp(1.055556)" departLane="best" departSpeed="max"/>
    <flow id="bg_ns1" type="bg" route="r_ns1" begin="0" end="900" period="exp(0.041667)" departLane="best" departSpeed="max"/>
    <flow id="bg_sn1" type="bg" route="r_sn1" begin="0" end="900" period="exp(0.041667)" departLane="best" departSpeed="max"/>
    <flow id="bg_ns2" type="bg" route="r_ns2" begin="0" end="900" period="exp(0.041667)" departLane="best" departSpeed="max"/>
    <flow id="bg_sn2" type="bg" route="r_sn2" begin="0" end="900" period="exp(0.041667)" departLane="best" departSpeed="max"/>
    <flow id="bg_ns3" type="bg" route="r_ns3" begin="0" end="900" period="exp(0.041667)" departLane="best" departSpeed="max"/>
    <flow id="bg_sn3" type="bg" route="r_sn3" begin="0" end="900" period="exp(0.041667)" departLane="best" departSpeed="max"/>
</routes>
