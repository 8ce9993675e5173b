<?xml version="1.0" encoding="UTF-8"?>
<!-- Five two-way one-lane roads; lane width 3.2 m; netconvert's default connections (every movement but the U-turn). -->
<edges>
    <edge id="E2C" from="E" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2E" from="C" to="E" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="NE2C" from="NE" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2NE" from="C" to="NE" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="NW2C" from="NW" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2NW" from="C" to="NW" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="SW2C" from="SW" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2SW" from="C" to="SW" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="S2C" from="S" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2S" from="C" to="S" numLanes="1" speed="13.89" width="3.2" priority="1"/>
</edges>
