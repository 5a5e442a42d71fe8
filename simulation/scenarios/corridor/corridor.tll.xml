<?xml version="1.0" encoding="UTF-8"?>
<!-- Fixed-time plan of DESIGN.md §6: cycle 90 s = main G 50, y 4, all-red 2, side G 28, y 4, all-red 2.
     Link indices (netconvert, 14 per signal): 3-6 and 10-13 main street (left turns permissive 'g'),
     0-2 and 7-9 cross street. -->
<tlLogics xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/tllogic_file.xsd">
    <tlLogic id="J1" type="static" programID="0" offset="0">
        <phase duration="50" state="rrrGGGgrrrGGGg"/>
        <phase duration="4"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="28" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="J2" type="static" programID="0" offset="25">
        <phase duration="50" state="rrrGGGgrrrGGGg"/>
        <phase duration="4"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="28" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="J3" type="static" programID="0" offset="55">
        <phase duration="50" state="rrrGGGgrrrGGGg"/>
        <phase duration="4"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="28" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
</tlLogics>
