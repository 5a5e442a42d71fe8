<additional>
    <tlLogic id="J1" type="static" programID="fixed" offset="0">
        <phase duration="50" state="rrrGGGgrrrGGGg" />
        <phase duration="4" state="rrryyyyrrryyyy" />
        <phase duration="2" state="rrrrrrrrrrrrrr" />
        <phase duration="28" state="GGgrrrrGGgrrrr" />
        <phase duration="4" state="yyyrrrryyyrrrr" />
        <phase duration="2" state="rrrrrrrrrrrrrr" />
    </tlLogic>
    
  <tlLogic id="J1" type="static" programID="side" offset="0">
    <phase duration="30" state="rrrGGGgrrrGGGg"/><phase duration="4" state="rrryyyyrrryyyy"/>
    <phase duration="2" state="rrrrrrrrrrrrrr"/><phase duration="48" state="GGgrrrrGGgrrrr"/>
    <phase duration="4" state="yyyrrrryyyrrrr"/><phase duration="2" state="rrrrrrrrrrrrrr"/>
  </tlLogic>
  <WAUT startProg="fixed" refTime="0" id="tod"><wautSwitch time="300" to="side"/></WAUT>
  <wautJunction wautID="tod" junctionID="J1"/>
</additional>