<?xml version="1.0" encoding="UTF-8"?>
<!-- Main road E-W: two lanes each way; minor road N-S (skewed 70°): one lane each way. Lane width 3.2 m. -->
<edges>
    <edge id="E2C" from="E" to="C" numLanes="2" speed="13.89" width="3.2" priority="2"/>
    <edge id="C2E" from="C" to="E" numLanes="2" speed="13.89" width="3.2" priority="2"/>
    <edge id="W2C" from="W" to="C" numLanes="2" speed="13.89" width="3.2" priority="2"/>
    <edge id="C2W" from="C" to="W" numLanes="2" speed="13.89" width="3.2" priority="2"/>
    <edge id="N2C" from="N" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2N" from="C" to="N" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="S2C" from="S" to="C" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="C2S" from="C" to="S" numLanes="1" speed="13.89" width="3.2" priority="1"/>
</edges>
