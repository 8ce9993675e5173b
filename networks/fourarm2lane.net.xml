<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T19:18:14.226092+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpovkiz6mu/fourarm2lane.nod.xml"/>
        <edge-files value="/work/main/networks/src/fourarm2lane.edg.xml"/>
        <connection-files value="/work/main/networks/src/fourarm2lane.con.xml"/>
    </input>

    <output>
        <output-file value="/work/main/networks/fourarm2lane.net.xml"/>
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

    <location netOffset="50.40,50.40" convBoundary="0.00,0.00,100.80,100.80" origBoundary="-50.40,-50.40,50.40,50.40" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="6.51" length="9.03" width="3.20" shape="45.60,60.80 45.25,58.35 44.20,56.60 42.45,55.55 40.00,55.20"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="13.89" length="20.80" width="3.20" shape="45.60,60.80 45.60,40.00"/>
        <lane id=":C_1_1" index="1" speed="13.89" length="20.80" width="3.20" shape="48.80,60.80 48.80,40.00"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="9.26" length="19.35" width="3.20" shape="48.80,60.80 49.55,55.55 51.80,51.80 55.55,49.55 60.80,48.80"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="6.51" length="9.03" width="3.20" shape="60.80,55.20 58.35,55.55 56.60,56.60 55.55,58.35 55.20,60.80"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" speed="13.89" length="20.80" width="3.20" shape="60.80,55.20 40.00,55.20"/>
        <lane id=":C_5_1" index="1" speed="13.89" length="20.80" width="3.20" shape="60.80,52.00 40.00,52.00"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" speed="9.26" length="19.35" width="3.20" shape="60.80,52.00 55.55,51.25 51.80,49.00 49.55,45.25 48.80,40.00"/>
    </edge>
    <edge id=":C_8" function="internal">
        <lane id=":C_8_0" index="0" speed="6.51" length="9.03" width="3.20" shape="55.20,40.00 55.55,42.45 56.60,44.20 58.35,45.25 60.80,45.60"/>
    </edge>
    <edge id=":C_9" function="internal">
        <lane id=":C_9_0" index="0" speed="13.89" length="20.80" width="3.20" shape="55.20,40.00 55.20,60.80"/>
        <lane id=":C_9_1" index="1" speed="13.89" length="20.80" width="3.20" shape="52.00,40.00 52.00,60.80"/>
    </edge>
    <edge id=":C_11" function="internal">
        <lane id=":C_11_0" index="0" speed="9.26" length="19.35" width="3.20" shape="52.00,40.00 51.25,45.25 49.00,49.00 45.25,51.25 40.00,52.00"/>
    </edge>
    <edge id=":C_12" function="internal">
        <lane id=":C_12_0" index="0" speed="6.51" length="9.03" width="3.20" shape="40.00,45.60 42.45,45.25 44.20,44.20 45.25,42.45 45.60,40.00"/>
    </edge>
    <edge id=":C_13" function="internal">
        <lane id=":C_13_0" index="0" speed="13.89" length="20.80" width="3.20" shape="40.00,45.60 60.80,45.60"/>
        <lane id=":C_13_1" index="1" speed="13.89" length="20.80" width="3.20" shape="40.00,48.80 60.80,48.80"/>
    </edge>
    <edge id=":C_15" function="internal">
        <lane id=":C_15_0" index="0" speed="9.26" length="19.35" width="3.20" shape="40.00,48.80 45.25,49.55 49.00,51.80 51.25,55.55 52.00,60.80"/>
    </edge>

    <edge id="C2E" from="C" to="E" priority="-1">
        <lane id="C2E_0" index="0" speed="13.89" length="40.00" width="3.20" shape="60.80,45.60 100.80,45.60"/>
        <lane id="C2E_1" index="1" speed="13.89" length="40.00" width="3.20" shape="60.80,48.80 100.80,48.80"/>
    </edge>
    <edge id="C2N" from="C" to="N" priority="-1">
        <lane id="C2N_0" index="0" speed="13.89" length="40.00" width="3.20" shape="55.20,60.80 55.20,100.80"/>
        <lane id="C2N_1" index="1" speed="13.89" length="40.00" width="3.20" shape="52.00,60.80 52.00,100.80"/>
    </edge>
    <edge id="C2S" from="C" to="S" priority="-1">
        <lane id="C2S_0" index="0" speed="13.89" length="40.00" width="3.20" shape="45.60,40.00 45.60,0.00"/>
        <lane id="C2S_1" index="1" speed="13.89" length="40.00" width="3.20" shape="48.80,40.00 48.80,0.00"/>
    </edge>
    <edge id="C2W" from="C" to="W" priority="-1">
        <lane id="C2W_0" index="0" speed="13.89" length="40.00" width="3.20" shape="40.00,55.20 0.00,55.20"/>
        <lane id="C2W_1" index="1" speed="13.89" length="40.00" width="3.20" shape="40.00,52.00 0.00,52.00"/>
    </edge>
    <edge id="E2C" from="E" to="C" priority="-1">
        <lane id="E2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="100.80,55.20 60.80,55.20"/>
        <lane id="E2C_1" index="1" speed="13.89" length="40.00" width="3.20" shape="100.80,52.00 60.80,52.00"/>
    </edge>
    <edge id="N2C" from="N" to="C" priority="-1">
        <lane id="N2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="45.60,100.80 45.60,60.80"/>
        <lane id="N2C_1" index="1" speed="13.89" length="40.00" width="3.20" shape="48.80,100.80 48.80,60.80"/>
    </edge>
    <edge id="S2C" from="S" to="C" priority="-1">
        <lane id="S2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="55.20,0.00 55.20,40.00"/>
        <lane id="S2C_1" index="1" speed="13.89" length="40.00" width="3.20" shape="52.00,0.00 52.00,40.00"/>
    </edge>
    <edge id="W2C" from="W" to="C" priority="-1">
        <lane id="W2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="0.00,45.60 40.00,45.60"/>
        <lane id="W2C_1" index="1" speed="13.89" length="40.00" width="3.20" shape="0.00,48.80 40.00,48.80"/>
    </edge>

    <junction id="C" type="right_before_left" x="50.40" y="50.40" incLanes="N2C_0 N2C_1 E2C_0 E2C_1 S2C_0 S2C_1 W2C_0 W2C_1" intLanes=":C_0_0 :C_1_0 :C_1_1 :C_3_0 :C_4_0 :C_5_0 :C_5_1 :C_7_0 :C_8_0 :C_9_0 :C_9_1 :C_11_0 :C_12_0 :C_13_0 :C_13_1 :C_15_0" shape="44.00,60.80 56.80,60.80 57.00,59.22 57.24,58.58 57.59,58.03 58.03,57.59 58.58,57.24 59.22,57.00 59.96,56.85 60.80,56.80 60.80,44.00 59.22,43.80 58.58,43.56 58.03,43.21 57.59,42.77 57.24,42.22 57.00,41.58 56.85,40.84 56.80,40.00 44.00,40.00 43.80,41.58 43.56,42.22 43.21,42.77 42.77,43.21 42.22,43.56 41.58,43.80 40.84,43.95 40.00,44.00 40.00,56.80 41.58,57.00 42.22,57.24 42.77,57.59 43.21,58.03 43.56,58.58 43.80,59.22 43.95,59.96">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1111000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1111000000000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1110011000000000" foes="1110011011100000" cont="0"/>
        <request index="4"  response="0000000000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000000000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000000000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110000000001110" foes="0110111000001110" cont="0"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000011110000" foes="1110000011111000" cont="0"/>
        <request index="10" response="0000000011110000" foes="1110000011111000" cont="0"/>
        <request index="11" response="0000000011100110" foes="1110000011100110" cont="0"/>
        <request index="12" response="0000000000000000" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100000000" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100000000" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001100000" foes="0000111001101110" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="100.80" y="50.40" incLanes="C2E_0 C2E_1" intLanes="" shape="100.80,50.40 100.80,44.00 100.80,50.40"/>
    <junction id="N" type="dead_end" x="50.40" y="100.80" incLanes="C2N_0 C2N_1" intLanes="" shape="50.40,100.80 56.80,100.80 50.40,100.80"/>
    <junction id="S" type="dead_end" x="50.40" y="0.00" incLanes="C2S_0 C2S_1" intLanes="" shape="50.40,0.00 44.00,0.00 50.40,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="50.40" incLanes="C2W_0 C2W_1" intLanes="" shape="0.00,50.40 0.00,56.80 0.00,50.40"/>

    <connection from="E2C" to="C2N" fromLane="0" toLane="0" via=":C_4_0" dir="r" state="M"/>
    <connection from="E2C" to="C2W" fromLane="0" toLane="0" via=":C_5_0" dir="s" state="="/>
    <connection from="E2C" to="C2W" fromLane="1" toLane="1" via=":C_5_1" dir="s" state="="/>
    <connection from="E2C" to="C2S" fromLane="1" toLane="1" via=":C_7_0" dir="l" state="="/>
    <connection from="N2C" to="C2W" fromLane="0" toLane="0" via=":C_0_0" dir="r" state="M"/>
    <connection from="N2C" to="C2S" fromLane="0" toLane="0" via=":C_1_0" dir="s" state="="/>
    <connection from="N2C" to="C2S" fromLane="1" toLane="1" via=":C_1_1" dir="s" state="="/>
    <connection from="N2C" to="C2E" fromLane="1" toLane="1" via=":C_3_0" dir="l" state="="/>
    <connection from="S2C" to="C2E" fromLane="0" toLane="0" via=":C_8_0" dir="r" state="M"/>
    <connection from="S2C" to="C2N" fromLane="0" toLane="0" via=":C_9_0" dir="s" state="="/>
    <connection from="S2C" to="C2N" fromLane="1" toLane="1" via=":C_9_1" dir="s" state="="/>
    <connection from="S2C" to="C2W" fromLane="1" toLane="1" via=":C_11_0" dir="l" state="="/>
    <connection from="W2C" to="C2S" fromLane="0" toLane="0" via=":C_12_0" dir="r" state="M"/>
    <connection from="W2C" to="C2E" fromLane="0" toLane="0" via=":C_13_0" dir="s" state="="/>
    <connection from="W2C" to="C2E" fromLane="1" toLane="1" via=":C_13_1" dir="s" state="="/>
    <connection from="W2C" to="C2N" fromLane="1" toLane="1" via=":C_15_0" dir="l" state="="/>

    <connection from=":C_0" to="C2W" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_1" to="C2S" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_1" to="C2S" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_3" to="C2E" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_4" to="C2N" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_5" to="C2W" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_5" to="C2W" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_7" to="C2S" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_8" to="C2E" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_9" to="C2N" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_9" to="C2N" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_11" to="C2W" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_12" to="C2S" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_13" to="C2E" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_13" to="C2E" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_15" to="C2N" fromLane="0" toLane="1" dir="l" state="M"/>

</net>
