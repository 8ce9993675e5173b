<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:20:39.854704+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpj6wt3jg6/tjunction.nod.xml"/>
        <edge-files value="/work/main/networks/src/tjunction.edg.xml"/>
        <connection-files value="/work/main/networks/src/tjunction.con.xml"/>
    </input>

    <output>
        <output-file value="/work/main/networks/tjunction.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
        <junctions.corner-detail value="8"/>
    </junctions>

    <report>
        <no-warnings value="false"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="8" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="47.20,47.20" convBoundary="0.00,0.00,94.40,47.20" origBoundary="-47.20,-47.20,47.20,0.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="13.89" length="14.40" width="3.20" shape="54.40,48.80 40.00,48.80"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="8.00" length="4.07" width="3.20" shape="54.40,48.80 50.55,48.25 50.40,48.16"/>
    </edge>
    <edge id=":C_6" function="internal">
        <lane id=":C_6_0" index="0" speed="8.00" length="10.13" width="3.20" shape="50.40,48.16 47.80,46.60 46.15,43.85 45.60,40.00"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" speed="6.51" length="9.03" width="3.20" shape="48.80,40.00 49.15,42.45 50.20,44.20 51.95,45.25 54.40,45.60"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="8.00" length="14.19" width="3.20" shape="48.80,40.00 48.25,43.85 46.60,46.60 43.85,48.25 40.00,48.80"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="6.51" length="9.03" width="3.20" shape="40.00,45.60 42.45,45.25 44.20,44.20 45.25,42.45 45.60,40.00"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" speed="13.89" length="14.40" width="3.20" shape="40.00,45.60 54.40,45.60"/>
    </edge>

    <edge id="C2E" from="C" to="E" priority="2">
        <lane id="C2E_0" index="0" speed="13.89" length="40.00" width="3.20" shape="54.40,45.60 94.40,45.60"/>
    </edge>
    <edge id="C2S" from="C" to="S" priority="1">
        <lane id="C2S_0" index="0" speed="13.89" length="40.00" width="3.20" shape="45.60,40.00 45.60,0.00"/>
    </edge>
    <edge id="C2W" from="C" to="W" priority="2">
        <lane id="C2W_0" index="0" speed="13.89" length="40.00" width="3.20" shape="40.00,48.80 0.00,48.80"/>
    </edge>
    <edge id="E2C" from="E" to="C" priority="2">
        <lane id="E2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="94.40,48.80 54.40,48.80"/>
    </edge>
    <edge id="S2C" from="S" to="C" priority="1">
        <lane id="S2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="48.80,0.00 48.80,40.00"/>
    </edge>
    <edge id="W2C" from="W" to="C" priority="2">
        <lane id="W2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="0.00,45.60 40.00,45.60"/>
    </edge>

    <junction id="C" type="priority" x="47.20" y="47.20" incLanes="E2C_0 S2C_0 W2C_0" intLanes=":C_0_0 :C_6_0 :C_2_0 :C_3_0 :C_4_0 :C_5_0" shape="54.40,50.40 54.40,44.00 52.82,43.80 52.18,43.56 51.63,43.21 51.19,42.77 50.84,42.22 50.60,41.58 50.45,40.84 50.40,40.00 44.00,40.00 43.80,41.58 43.56,42.22 43.21,42.77 42.77,43.21 42.22,43.56 41.58,43.80 40.84,43.95 40.00,44.00 40.00,50.40">
        <request index="0" response="000000" foes="001000" cont="0"/>
        <request index="1" response="110000" foes="111000" cont="1"/>
        <request index="2" response="100000" foes="100000" cont="0"/>
        <request index="3" response="100011" foes="100011" cont="0"/>
        <request index="4" response="000000" foes="000010" cont="0"/>
        <request index="5" response="000000" foes="001110" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="94.40" y="47.20" incLanes="C2E_0" intLanes="" shape="94.40,47.20 94.40,44.00 94.40,47.20"/>
    <junction id="S" type="dead_end" x="47.20" y="0.00" incLanes="C2S_0" intLanes="" shape="47.20,0.00 44.00,0.00 47.20,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="47.20" incLanes="C2W_0" intLanes="" shape="0.00,47.20 0.00,50.40 0.00,47.20"/>

    <junction id=":C_6_0" type="internal" x="50.40" y="48.16" incLanes=":C_1_0 W2C_0" intLanes=":C_3_0 :C_4_0 :C_5_0"/>

    <connection from="E2C" to="C2W" fromLane="0" toLane="0" via=":C_0_0" dir="s" state="M"/>
    <connection from="E2C" to="C2S" fromLane="0" toLane="0" via=":C_1_0" dir="l" state="m"/>
    <connection from="S2C" to="C2E" fromLane="0" toLane="0" via=":C_2_0" dir="r" state="m"/>
    <connection from="S2C" to="C2W" fromLane="0" toLane="0" via=":C_3_0" dir="l" state="m"/>
    <connection from="W2C" to="C2S" fromLane="0" toLane="0" via=":C_4_0" dir="r" state="M"/>
    <connection from="W2C" to="C2E" fromLane="0" toLane="0" via=":C_5_0" dir="s" state="M"/>

    <connection from=":C_0" to="C2W" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_1" to="C2S" fromLane="0" toLane="0" via=":C_6_0" dir="l" state="m"/>
    <connection from=":C_6" to="C2S" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_2" to="C2E" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_3" to="C2W" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_4" to="C2S" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_5" to="C2E" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
