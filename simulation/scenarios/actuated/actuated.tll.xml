<?xml version="1.0" encoding="UTF-8"?>
<!-- The arterial's signals (../arterial/arterial.tll.xml: same phase sequences, link indices and
     offsets) as SUMO actuated programs, gap-based with SUMO's default detectors (one induction loop
     per incoming lane, placed by SUMO when it loads the net; default max-gap 3 s), as an OSM import
     through osmWebWizard (netconvert tls.default-type actuated) gives them. The advisory must cope
     with signals whose phase ends are uncertain: a green ends between minDur and maxDur, once the
     detectors of its lanes see a gap.
     Green phases: duration = the fixed plan's green (SUMO's first phase length and the figure a
     static reading shows), minDur 15 s arterial through, 10 s side streets, 6 s protected lefts;
     maxDur 1.5 x the fixed green on the arterial and the protected lefts, 1.3 x on the side
     streets. Yellow and all-red phases are fixed (no minDur/maxDur).
     Link indices (netconvert, 14 per signal, the same at every signal): 0-2 north side street (right,
     through, left), 3-6 westbound arterial (3 right, 4-5 through, 6 left), 7-9 south side street,
     10-13 eastbound arterial (10 right, 11-12 through, 13 left).
     K1, K3, K5: two phases, arterial lefts permissive ('g').
     K2: protected-permissive lefts from the bays (lead left 'G', then permissive 'g' with the through).
     K4: protected-only lefts from the bays (lead left phase with its own yellow).
     Side-street lefts are permissive everywhere. -->
<tlLogics xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/tllogic_file.xsd">
    <tlLogic id="K1" type="actuated" programID="0" offset="0">
        <phase duration="48" minDur="15" maxDur="72" state="rrrGGGgrrrGGGg"/>
        <phase duration="4"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="30" minDur="10" maxDur="39" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="K2" type="actuated" programID="0" offset="37">
        <phase duration="12" minDur="6"  maxDur="18" state="rrrrrrGrrrrrrG"/>
        <phase duration="52" minDur="15" maxDur="78" state="rrrGGGgrrrGGGg"/>
        <phase duration="4"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="34" minDur="10" maxDur="44" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="K3" type="actuated" programID="0" offset="71">
        <phase duration="44" minDur="15" maxDur="66" state="rrrGGGgrrrGGGg"/>
        <phase duration="4"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="24" minDur="10" maxDur="31" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="K4" type="actuated" programID="0" offset="13">
        <phase duration="14" minDur="6"  maxDur="21" state="rrrrrrGrrrrrrG"/>
        <phase duration="3"  state="rrrrrryrrrrrry"/>
        <phase duration="1"  state="rrrrrrrrrrrrrr"/>
        <phase duration="56" minDur="15" maxDur="84" state="rrrGGGrrrrGGGr"/>
        <phase duration="4"  state="rrryyyrrrryyyr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="34" minDur="10" maxDur="44" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
    <tlLogic id="K5" type="actuated" programID="0" offset="52">
        <phase duration="54" minDur="15" maxDur="81" state="rrrGGGgrrrGGGg"/>
        <phase duration="4"  state="rrryyyyrrryyyy"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
        <phase duration="34" minDur="10" maxDur="44" state="GGgrrrrGGgrrrr"/>
        <phase duration="4"  state="yyyrrrryyyrrrr"/>
        <phase duration="2"  state="rrrrrrrrrrrrrr"/>
    </tlLogic>
</tlLogics>
