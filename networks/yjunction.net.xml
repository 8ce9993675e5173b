<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-25T11:21:24.560149+00:00 by Eclipse SUMO netconvert 1.29.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpt6jwyf4f/yjunction.nod.xml"/>
        <edge-files value="/work/main/networks/src/yjunction.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/main/networks/yjunction.net.xml"/>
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

    <location netOffset="38.24,22.08" convBoundary="0.00,0.00,76.49,66.24" origBoundary="-38.24,-22.08,38.24,44.16" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="6.75" length="5.88" width="3.20" shape="36.64,26.24 36.46,24.72 35.94,23.41 35.06,22.30 33.84,21.39"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="8.31" length="9.24" width="3.20" shape="36.64,26.24 36.92,23.86 37.74,21.79 39.12,20.04 41.04,18.62"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" speed="6.75" length="5.88" width="3.20" shape="42.64,21.39 41.42,22.30 40.54,23.41 40.02,24.72 39.84,26.24"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="8.31" length="9.24" width="3.20" shape="42.64,21.39 40.44,22.34 38.24,22.66 36.04,22.34 33.84,21.39"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="6.75" length="5.88" width="3.20" shape="35.44,18.62 36.84,19.22 38.24,19.42 39.64,19.22 41.04,18.62"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" speed="8.31" length="9.24" width="3.20" shape="35.44,18.62 37.37,20.04 38.74,21.79 39.57,23.86 39.84,26.24"/>
    </edge>

    <edge id="C2N" from="C" to="N" priority="1">
        <lane id="C2N_0" index="0" speed="13.89" length="40.00" width="3.20" shape="39.84,26.24 39.84,66.24"/>
    </edge>
    <edge id="C2SE" from="C" to="SE" priority="1">
        <lane id="C2SE_0" index="0" speed="13.89" length="40.01" width="3.20" shape="41.04,18.62 75.69,-1.39"/>
    </edge>
    <edge id="C2SW" from="C" to="SW" priority="1">
        <lane id="C2SW_0" index="0" speed="13.89" length="40.00" width="3.20" shape="33.84,21.39 -0.80,1.39"/>
    </edge>
    <edge id="N2C" from="N" to="C" priority="1">
        <lane id="N2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="36.64,66.24 36.64,26.24"/>
    </edge>
    <edge id="SE2C" from="SE" to="C" priority="1">
        <lane id="SE2C_0" index="0" speed="13.89" length="40.01" width="3.20" shape="77.29,1.39 42.64,21.39"/>
    </edge>
    <edge id="SW2C" from="SW" to="C" priority="1">
        <lane id="SW2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="0.80,-1.39 35.44,18.62"/>
    </edge>

    <junction id="C" type="right_before_left" x="38.24" y="22.08" incLanes="N2C_0 SE2C_0 SW2C_0" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_5_0" shape="35.04,26.24 41.44,26.24 41.54,25.27 41.66,24.83 41.84,24.41 42.06,24.03 42.33,23.67 42.65,23.34 43.02,23.04 43.44,22.77 40.24,17.23 39.35,17.63 38.91,17.74 38.46,17.80 38.02,17.80 37.57,17.74 37.13,17.63 36.68,17.46 36.24,17.23 33.04,22.77 33.83,23.34 34.15,23.67 34.42,24.03 34.64,24.41 34.82,24.83 34.94,25.27 35.02,25.74">
        <request index="0" response="000000" foes="001000" cont="0"/>
        <request index="1" response="110000" foes="111000" cont="0"/>
        <request index="2" response="000000" foes="100000" cont="0"/>
        <request index="3" response="000011" foes="100011" cont="0"/>
        <request index="4" response="000000" foes="000010" cont="0"/>
        <request index="5" response="001100" foes="001110" cont="0"/>
    </junction>
    <junction id="N" type="dead_end" x="38.24" y="66.24" incLanes="C2N_0" intLanes="" shape="38.24,66.24 41.44,66.24 38.24,66.24"/>
    <junction id="SE" type="dead_end" x="76.49" y="0.00" incLanes="C2SE_0" intLanes="" shape="76.49,0.00 74.89,-2.77 76.49,-0.00"/>
    <junction id="SW" type="dead_end" x="0.00" y="0.00" incLanes="C2SW_0" intLanes="" shape="0.00,0.00 -1.60,2.77 0.00,0.00"/>

    <connection from="N2C" to="C2SW" fromLane="0" toLane="0" via=":C_0_0" dir="r" state="M"/>
    <connection from="N2C" to="C2SE" fromLane="0" toLane="0" via=":C_1_0" dir="l" state="="/>
    <connection from="SE2C" to="C2N" fromLane="0" toLane="0" via=":C_2_0" dir="r" state="M"/>
    <connection from="SE2C" to="C2SW" fromLane="0" toLane="0" via=":C_3_0" dir="l" state="="/>
    <connection from="SW2C" to="C2SE" fromLane="0" toLane="0" via=":C_4_0" dir="r" state="M"/>
    <connection from="SW2C" to="C2N" fromLane="0" toLane="0" via=":C_5_0" dir="l" state="="/>

    <connection from=":C_0" to="C2SW" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_1" to="C2SE" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_2" to="C2N" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_3" to="C2SW" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_4" to="C2SE" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_5" to="C2N" fromLane="0" toLane="0" dir="l" state="M"/>

</net>
