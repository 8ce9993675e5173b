<?xml version="1.0" encoding="UTF-8"?>
<!-- Three two-way one-lane roads; lane width 3.2 m; netconvert's default connections (every movement but the U-turn). -->
<edges>
    <edge id="N2C" from="N" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2N" from="C" to="N" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="SW2C" from="SW" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2SW" from="C" to="SW" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="SE2C" from="SE" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2SE" from="C" to="SE" numLanes="1" speed="13.89" width="3.2" priority="1"/>
</edges>
