<?xml version="1.0" encoding="UTF-8"?>
<!-- One lane each way everywhere, lane width 3.2 m. The main road (W-A-B-E) has priority 2, the side arms 1
     (this decides right of way at the priority junction A; at the allway_stop junction B it does not matter). -->
<edges>
    <edge id="W2A" from="W" to="A" numLanes="1" speed="13.89" width="3.2" priority="2"/>
    <edge id="A2W" from="A" to="W" numLanes="1" speed="13.89" width="3.2" priority="2"/>
    <edge id="A2B" from="A" to="B" numLanes="1" speed="13.89" width="3.2" priority="2"/>
    <edge id="B2A" from="B" to="A" numLanes="1" speed="13.89" width="3.2" priority="2"/>
    <edge id="B2E" from="B" to="E" numLanes="1" speed="13.89" width="3.2" priority="2"/>
    <edge id="E2B" from="E" to="B" numLanes="1" speed="13.89" width="3.2" priority="2"/>
    <edge id="NA2A" from="NA" to="A" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="A2NA" from="A" to="NA" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="SA2A" from="SA" to="A" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="A2SA" from="A" to="SA" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="NB2B" from="NB" to="B" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="B2NB" from="B" to="NB" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="SB2B" from="SB" to="B" numLanes="1" speed="13.89" width="3.2" priority="1"/>
    <edge id="B2SB" from="B" to="SB" numLanes="1" speed="13.89" width="3.2" priority="1"/>
</edges>
