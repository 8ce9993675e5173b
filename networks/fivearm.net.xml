<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-25T11:21:24.998390+00:00 by Eclipse SUMO netconvert 1.29.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpu1sbp8d7/fivearm.nod.xml"/>
        <edge-files value="/work/main/networks/src/fivearm.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/main/networks/fivearm.net.xml"/>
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

    <location netOffset="39.16,46.04" convBoundary="0.00,0.00,87.56,92.07" origBoundary="-39.16,-46.04,48.40,46.03" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="5.93" length="9.10" width="3.20" shape="40.24,54.53 39.08,52.17 37.54,51.01 35.62,51.05 33.30,52.27"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="13.89" length="15.22" width="3.20" shape="40.24,54.53 38.78,51.04 36.77,47.78 34.29,44.86 31.42,42.39"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" speed="13.89" length="17.18" width="3.20" shape="40.24,54.53 39.37,50.54 39.08,46.04 39.37,41.54 40.24,37.55"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="7.56" length="15.55" width="3.20" shape="40.24,54.53 39.46,50.11 40.43,46.96 43.13,45.07 47.56,44.44"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="5.93" length="9.09" width="3.20" shape="47.56,47.64 44.97,48.01 43.39,49.11 42.83,50.96 43.28,53.54"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" speed="13.89" length="15.22" width="3.20" shape="47.56,47.64 43.80,47.95 40.07,48.85 36.53,50.31 33.30,52.27"/>
    </edge>
    <edge id=":C_6" function="internal">
        <lane id=":C_6_0" index="0" speed="13.89" length="17.18" width="3.20" shape="47.56,47.64 43.50,47.23 39.13,46.12 34.95,44.45 31.42,42.39"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" speed="7.56" length="15.55" width="3.20" shape="47.56,47.64 43.13,47.01 40.43,45.12 39.46,41.97 40.24,37.55"/>
    </edge>
    <edge id=":C_8" function="internal">
        <lane id=":C_8_0" index="0" speed="5.93" length="9.10" width="3.20" shape="43.28,38.54 42.83,41.12 43.39,42.97 44.97,44.07 47.56,44.44"/>
    </edge>
    <edge id=":C_9" function="internal">
        <lane id=":C_9_0" index="0" speed="13.89" length="15.22" width="3.20" shape="43.28,38.54 42.41,42.22 42.12,46.04 42.41,49.86 43.28,53.54"/>
    </edge>
    <edge id=":C_10" function="internal">
        <lane id=":C_10_0" index="0" speed="13.89" length="17.18" width="3.20" shape="43.28,38.54 41.64,42.28 39.23,46.09 36.35,49.56 33.30,52.27"/>
    </edge>
    <edge id=":C_11" function="internal">
        <lane id=":C_11_0" index="0" speed="7.56" length="15.55" width="3.20" shape="43.28,38.54 41.31,42.56 38.68,44.55 35.38,44.49 31.42,42.39"/>
    </edge>
    <edge id=":C_12" function="internal">
        <lane id=":C_12_0" index="0" speed="5.93" length="9.09" width="3.20" shape="33.30,39.80 35.62,41.03 37.54,41.06 39.08,39.90 40.24,37.55"/>
    </edge>
    <edge id=":C_13" function="internal">
        <lane id=":C_13_0" index="0" speed="13.89" length="15.22" width="3.20" shape="33.30,39.80 36.53,41.77 40.07,43.22 43.80,44.13 47.56,44.44"/>
    </edge>
    <edge id=":C_14" function="internal">
        <lane id=":C_14_0" index="0" speed="13.89" length="17.18" width="3.20" shape="33.30,39.80 36.35,42.52 39.23,45.99 41.64,49.80 43.28,53.54"/>
    </edge>
    <edge id=":C_15" function="internal">
        <lane id=":C_15_0" index="0" speed="7.56" length="15.55" width="3.20" shape="33.30,39.80 36.52,42.92 37.59,46.04 36.52,49.16 33.30,52.27"/>
    </edge>
    <edge id=":C_16" function="internal">
        <lane id=":C_16_0" index="0" speed="5.93" length="9.10" width="3.20" shape="31.42,49.69 33.30,47.86 33.93,46.04 33.30,44.22 31.42,42.39"/>
    </edge>
    <edge id=":C_17" function="internal">
        <lane id=":C_17_0" index="0" speed="13.89" length="15.22" width="3.20" shape="31.42,49.69 34.29,47.22 36.77,44.30 38.78,41.04 40.24,37.55"/>
    </edge>
    <edge id=":C_18" function="internal">
        <lane id=":C_18_0" index="0" speed="13.89" length="17.18" width="3.20" shape="31.42,49.69 34.95,47.63 39.13,45.96 43.50,44.85 47.56,44.44"/>
    </edge>
    <edge id=":C_19" function="internal">
        <lane id=":C_19_0" index="0" speed="7.56" length="15.55" width="3.20" shape="31.42,49.69 35.38,47.59 38.68,47.53 41.31,49.52 43.28,53.54"/>
    </edge>

    <edge id="C2E" from="C" to="E" priority="1">
        <lane id="C2E_0" index="0" speed="13.89" length="40.00" width="3.20" shape="47.56,44.44 87.56,44.44"/>
    </edge>
    <edge id="C2NE" from="C" to="NE" priority="1">
        <lane id="C2NE_0" index="0" speed="13.89" length="40.00" width="3.20" shape="43.28,53.54 55.64,91.58"/>
    </edge>
    <edge id="C2NW" from="C" to="NW" priority="1">
        <lane id="C2NW_0" index="0" speed="13.89" length="40.00" width="3.20" shape="33.30,52.27 0.94,75.78"/>
    </edge>
    <edge id="C2S" from="C" to="S" priority="1">
        <lane id="C2S_0" index="0" speed="13.89" length="40.00" width="3.20" shape="40.24,37.55 52.60,-0.49"/>
    </edge>
    <edge id="C2SW" from="C" to="SW" priority="1">
        <lane id="C2SW_0" index="0" speed="13.89" length="39.99" width="3.20" shape="31.42,42.39 -0.93,18.88"/>
    </edge>
    <edge id="E2C" from="E" to="C" priority="1">
        <lane id="E2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="87.56,47.64 47.56,47.64"/>
    </edge>
    <edge id="NE2C" from="NE" to="C" priority="1">
        <lane id="NE2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="52.60,92.56 40.24,54.53"/>
    </edge>
    <edge id="NW2C" from="NW" to="C" priority="1">
        <lane id="NW2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="-0.94,73.20 31.42,49.69"/>
    </edge>
    <edge id="S2C" from="S" to="C" priority="1">
        <lane id="S2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="55.64,0.49 43.28,38.54"/>
    </edge>
    <edge id="SW2C" from="SW" to="C" priority="1">
        <lane id="SW2C_0" index="0" speed="13.89" length="39.99" width="3.20" shape="0.95,16.30 33.30,39.80"/>
    </edge>

    <junction id="C" type="right_before_left" x="39.16" y="46.04" incLanes="NE2C_0 E2C_0 S2C_0 SW2C_0 NW2C_0" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_5_0 :C_6_0 :C_7_0 :C_8_0 :C_9_0 :C_10_0 :C_11_0 :C_12_0 :C_13_0 :C_14_0 :C_15_0 :C_16_0 :C_17_0 :C_18_0 :C_19_0" shape="38.71,55.02 44.80,53.04 44.51,51.54 44.56,50.93 44.74,50.41 45.04,49.99 45.48,49.66 46.05,49.43 46.74,49.29 47.56,49.24 47.56,42.84 46.05,42.65 45.48,42.42 45.04,42.09 44.74,41.67 44.56,41.15 44.51,40.54 44.59,39.83 44.80,39.04 38.71,37.06 38.07,38.44 37.67,38.91 37.22,39.22 36.72,39.38 36.18,39.39 35.58,39.25 34.94,38.96 34.24,38.51 30.48,43.69 31.60,44.73 31.92,45.26 32.08,45.78 32.08,46.30 31.92,46.82 31.60,47.35 31.12,47.87 30.48,48.39 34.24,53.57 35.58,52.83 36.18,52.69 36.72,52.69 37.22,52.86 37.67,53.17 38.07,53.64 38.42,54.25">
        <request index="0"  response="00000000000000000000" foes="00001000010000100000" cont="0"/>
        <request index="1"  response="11110000000000000000" foes="11111000110001100000" cont="0"/>
        <request index="2"  response="11100111000000000000" foes="11100111110011100000" cont="0"/>
        <request index="3"  response="11000110001100000000" foes="11000110001111100000" cont="0"/>
        <request index="4"  response="00000000000000000000" foes="10000100001000000000" cont="0"/>
        <request index="5"  response="00000000000000001111" foes="10001100011000001111" cont="0"/>
        <request index="6"  response="01110000000000001110" foes="01111100111000001110" cont="0"/>
        <request index="7"  response="01100011000000001100" foes="01100011111000001100" cont="0"/>
        <request index="8"  response="00000000000000000000" foes="01000010000000001000" cont="0"/>
        <request index="9"  response="00000000000011110000" foes="11000110000011111000" cont="0"/>
        <request index="10" response="00000000000011100111" foes="11001110000011100111" cont="0"/>
        <request index="11" response="00110000000011000110" foes="00111110000011000110" cont="0"/>
        <request index="12" response="00000000000000000000" foes="00100000000010000100" cont="0"/>
        <request index="13" response="00000000111100000000" foes="01100000111110001100" cont="0"/>
        <request index="14" response="00000000111001110000" foes="11100000111001111100" cont="0"/>
        <request index="15" response="00000000110001100011" foes="11100000110001100011" cont="0"/>
        <request index="16" response="00000000000000000000" foes="00000000100001000010" cont="0"/>
        <request index="17" response="00001111000000000000" foes="00001111100011000110" cont="0"/>
        <request index="18" response="00001110011100000000" foes="00001110011111001110" cont="0"/>
        <request index="19" response="00001100011000110000" foes="00001100011000111110" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="87.56" y="46.04" incLanes="C2E_0" intLanes="" shape="87.56,46.04 87.56,42.84 87.56,46.04"/>
    <junction id="NE" type="dead_end" x="54.12" y="92.07" incLanes="C2NE_0" intLanes="" shape="54.12,92.07 57.16,91.08 54.12,92.07"/>
    <junction id="NW" type="dead_end" x="0.00" y="74.49" incLanes="C2NW_0" intLanes="" shape="0.00,74.49 1.88,77.08 0.00,74.49"/>
    <junction id="S" type="dead_end" x="54.12" y="0.00" incLanes="C2S_0" intLanes="" shape="54.12,-0.00 51.08,-0.99 54.12,-0.00"/>
    <junction id="SW" type="dead_end" x="0.01" y="17.59" incLanes="C2SW_0" intLanes="" shape="0.01,17.59 -1.87,20.18 0.01,17.59"/>

    <connection from="E2C" to="C2NE" fromLane="0" toLane="0" via=":C_4_0" dir="r" state="M"/>
    <connection from="E2C" to="C2NW" fromLane="0" toLane="0" via=":C_5_0" dir="R" state="="/>
    <connection from="E2C" to="C2SW" fromLane="0" toLane="0" via=":C_6_0" dir="s" state="="/>
    <connection from="E2C" to="C2S" fromLane="0" toLane="0" via=":C_7_0" dir="l" state="="/>
    <connection from="NE2C" to="C2NW" fromLane="0" toLane="0" via=":C_0_0" dir="r" state="M"/>
    <connection from="NE2C" to="C2SW" fromLane="0" toLane="0" via=":C_1_0" dir="R" state="="/>
    <connection from="NE2C" to="C2S" fromLane="0" toLane="0" via=":C_2_0" dir="s" state="="/>
    <connection from="NE2C" to="C2E" fromLane="0" toLane="0" via=":C_3_0" dir="l" state="="/>
    <connection from="NW2C" to="C2SW" fromLane="0" toLane="0" via=":C_16_0" dir="r" state="M"/>
    <connection from="NW2C" to="C2S" fromLane="0" toLane="0" via=":C_17_0" dir="R" state="="/>
    <connection from="NW2C" to="C2E" fromLane="0" toLane="0" via=":C_18_0" dir="s" state="="/>
    <connection from="NW2C" to="C2NE" fromLane="0" toLane="0" via=":C_19_0" dir="l" state="="/>
    <connection from="S2C" to="C2E" fromLane="0" toLane="0" via=":C_8_0" dir="r" state="M"/>
    <connection from="S2C" to="C2NE" fromLane="0" toLane="0" via=":C_9_0" dir="R" state="="/>
    <connection from="S2C" to="C2NW" fromLane="0" toLane="0" via=":C_10_0" dir="s" state="="/>
    <connection from="S2C" to="C2SW" fromLane="0" toLane="0" via=":C_11_0" dir="l" state="="/>
    <connection from="SW2C" to="C2S" fromLane="0" toLane="0" via=":C_12_0" dir="r" state="M"/>
    <connection from="SW2C" to="C2E" fromLane="0" toLane="0" via=":C_13_0" dir="R" state="="/>
    <connection from="SW2C" to="C2NE" fromLane="0" toLane="0" via=":C_14_0" dir="s" state="="/>
    <connection from="SW2C" to="C2NW" fromLane="0" toLane="0" via=":C_15_0" dir="l" state="="/>

    <connection from=":C_0" to="C2NW" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_1" to="C2SW" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from=":C_2" to="C2S" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_3" to="C2E" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_4" to="C2NE" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_5" to="C2NW" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from=":C_6" to="C2SW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_7" to="C2S" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_8" to="C2E" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_9" to="C2NE" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from=":C_10" to="C2NW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_11" to="C2SW" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_12" to="C2S" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_13" to="C2E" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from=":C_14" to="C2NE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_15" to="C2NW" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_16" to="C2SW" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_17" to="C2S" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from=":C_18" to="C2E" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_19" to="C2NE" fromLane="0" toLane="0" dir="l" state="M"/>

</net>
