<?xml version="1.0" encoding="UTF-8"?>
<!-- Reference corridor (DESIGN.md §6): main street along x, signals J1-J3, cross streets 300 m each side. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="W"  x="0.0"    y="0.0" type="priority"/>
    <node id="J1" x="600.0"  y="0.0" type="traffic_light" tl="J1"/>
    <node id="J2" x="1200.0" y="0.0" type="traffic_light" tl="J2"/>
    <node id="J3" x="1800.0" y="0.0" type="traffic_light" tl="J3"/>
    <node id="E"  x="2414.0" y="0.0" type="priority"/>
    <node id="N1" x="600.0"  y="300.0"  type="priority"/>
    <node id="S1" x="600.0"  y="-300.0" type="priority"/>
    <node id="N2" x="1200.0" y="300.0"  type="priority"/>
    <node id="S2" x="1200.0" y="-300.0" type="priority"/>
    <node id="N3" x="1800.0" y="300.0"  type="priority"/>
    <node id="S3" x="1800.0" y="-300.0" type="priority"/>
</nodes>
