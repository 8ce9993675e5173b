<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T00:20:39.642414+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpnz3_yctz/xxjh.nod.xml"/>
        <edge-files value="/work/main/networks/src/xxjh.edg.xml"/>
        <connection-files value="/work/main/networks/src/xxjh.con.xml"/>
    </input>

    <output>
        <output-file value="/work/main/networks/xxjh.net.xml"/>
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

    <location netOffset="47.20,47.20" convBoundary="0.00,0.00,94.40,94.40" origBoundary="-47.20,-47.20,47.20,47.20" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="13.89" length="14.40" width="3.20" shape="45.60,54.40 45.60,40.00"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="8.00" length="14.19" width="3.20" shape="45.60,54.40 46.15,50.55 47.80,47.80 50.55,46.15 54.40,45.60"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" speed="13.89" length="14.40" width="3.20" shape="54.40,48.80 40.00,48.80"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="13.89" length="14.40" width="3.20" shape="48.80,40.00 48.80,54.40"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="8.00" length="14.19" width="3.20" shape="48.80,40.00 48.25,43.85 46.60,46.60 43.85,48.25 40.00,48.80"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" speed="13.89" length="14.40" width="3.20" shape="40.00,45.60 54.40,45.60"/>
    </edge>

    <edge id="C2E" from="C" to="E" priority="-1">
        <lane id="C2E_0" index="0" speed="13.89" length="40.00" width="3.20" shape="54.40,45.60 94.40,45.60"/>
    </edge>
    <edge id="C2N" from="C" to="N" priority="-1">
        <lane id="C2N_0" index="0" speed="13.89" length="40.00" width="3.20" shape="48.80,54.40 48.80,94.40"/>
    </edge>
    <edge id="C2S" from="C" to="S" priority="-1">
        <lane id="C2S_0" index="0" speed="13.89" length="40.00" width="3.20" shape="45.60,40.00 45.60,0.00"/>
    </edge>
    <edge id="C2W" from="C" to="W" priority="-1">
        <lane id="C2W_0" index="0" speed="13.89" length="40.00" width="3.20" shape="40.00,48.80 0.00,48.80"/>
    </edge>
    <edge id="E2C" from="E" to="C" priority="-1">
        <lane id="E2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="94.40,48.80 54.40,48.80"/>
    </edge>
    <edge id="N2C" from="N" to="C" priority="-1">
        <lane id="N2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="45.60,94.40 45.60,54.40"/>
    </edge>
    <edge id="S2C" from="S" to="C" priority="-1">
        <lane id="S2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="48.80,0.00 48.80,40.00"/>
    </edge>
    <edge id="W2C" from="W" to="C" priority="-1">
        <lane id="W2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="0.00,45.60 40.00,45.60"/>
    </edge>

    <junction id="C" type="right_before_left" x="47.20" y="47.20" incLanes="N2C_0 E2C_0 S2C_0 W2C_0" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_5_0" shape="44.00,54.40 50.40,54.40 50.60,52.82 50.84,52.18 51.19,51.63 51.63,51.19 52.18,50.84 52.82,50.60 53.56,50.45 54.40,50.40 54.40,44.00 52.82,43.80 52.18,43.56 51.63,43.21 51.19,42.77 50.84,42.22 50.60,41.58 50.45,40.84 50.40,40.00 44.00,40.00 43.80,41.58 43.56,42.22 43.21,42.77 42.77,43.21 42.22,43.56 41.58,43.80 40.84,43.95 40.00,44.00 40.00,50.40 41.58,50.60 42.22,50.84 42.77,51.19 43.21,51.63 43.56,52.18 43.80,52.82 43.95,53.56">
        <request index="0" response="100000" foes="110100" cont="0"/>
        <request index="1" response="111000" foes="111100" cont="0"/>
        <request index="2" response="000011" foes="011011" cont="0"/>
        <request index="3" response="000100" foes="100110" cont="0"/>
        <request index="4" response="000101" foes="100111" cont="0"/>
        <request index="5" response="011000" foes="011011" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="94.40" y="47.20" incLanes="C2E_0" intLanes="" shape="94.40,47.20 94.40,44.00 94.40,47.20"/>
    <junction id="N" type="dead_end" x="47.20" y="94.40" incLanes="C2N_0" intLanes="" shape="47.20,94.40 50.40,94.40 47.20,94.40"/>
    <junction id="S" type="dead_end" x="47.20" y="0.00" incLanes="C2S_0" intLanes="" shape="47.20,0.00 44.00,0.00 47.20,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="47.20" incLanes="C2W_0" intLanes="" shape="0.00,47.20 0.00,50.40 0.00,47.20"/>

    <connection from="E2C" to="C2W" fromLane="0" toLane="0" via=":C_2_0" dir="s" state="="/>
    <connection from="N2C" to="C2S" fromLane="0" toLane="0" via=":C_0_0" dir="s" state="="/>
    <connection from="N2C" to="C2E" fromLane="0" toLane="0" via=":C_1_0" dir="l" state="="/>
    <connection from="S2C" to="C2N" fromLane="0" toLane="0" via=":C_3_0" dir="s" state="="/>
    <connection from="S2C" to="C2W" fromLane="0" toLane="0" via=":C_4_0" dir="l" state="="/>
    <connection from="W2C" to="C2E" fromLane="0" toLane="0" via=":C_5_0" dir="s" state="="/>

    <connection from=":C_0" to="C2S" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_1" to="C2E" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_2" to="C2W" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_3" to="C2N" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_4" to="C2W" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_5" to="C2E" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
