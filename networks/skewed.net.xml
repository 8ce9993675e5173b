<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T19:18:13.633923+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmp4vxmy2u5/skewed.nod.xml"/>
        <edge-files value="/work/main/networks/src/skewed.edg.xml"/>
        <connection-files value="/work/main/networks/src/skewed.con.xml"/>
    </input>

    <output>
        <output-file value="/work/main/networks/skewed.net.xml"/>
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

    <location netOffset="49.73,48.84" convBoundary="0.00,0.00,99.46,97.68" origBoundary="-49.73,-48.84,49.73,48.84" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="9.55" length="15.16" width="3.20" shape="52.32,60.64 50.60,57.58 47.97,55.39 44.43,54.08 39.99,53.64"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="13.89" length="23.95" width="3.20" shape="52.32,60.64 44.13,38.13"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" speed="8.23" length="19.09" width="3.20" shape="52.32,60.64 50.94,54.78 51.67,50.59 54.51,48.08 59.46,47.24"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="5.88" length="9.11" width="3.20" shape="59.46,53.64 56.85,54.01 55.29,55.12 54.78,56.96 55.33,59.55"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="13.89" length="19.47" width="3.20" shape="59.46,53.64 39.99,53.64"/>
        <lane id=":C_4_1" index="1" speed="13.89" length="19.47" width="3.20" shape="59.46,50.44 39.99,50.44"/>
    </edge>
    <edge id=":C_6" function="internal">
        <lane id=":C_6_0" index="0" speed="11.18" length="4.70" width="3.20" shape="59.46,50.44 54.82,49.73"/>
    </edge>
    <edge id=":C_14" function="internal">
        <lane id=":C_14_0" index="0" speed="11.18" length="16.36" width="3.20" shape="54.82,49.73 54.44,49.67 50.20,47.36 46.77,43.52 44.13,38.13"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" speed="9.55" length="15.17" width="3.20" shape="47.14,37.04 48.86,40.10 51.49,42.29 55.03,43.60 59.46,44.04"/>
    </edge>
    <edge id=":C_8" function="internal">
        <lane id=":C_8_0" index="0" speed="13.89" length="23.95" width="3.20" shape="47.14,37.04 55.33,59.55"/>
    </edge>
    <edge id=":C_9" function="internal">
        <lane id=":C_9_0" index="0" speed="8.23" length="19.09" width="3.20" shape="47.14,37.04 48.52,42.90 47.79,47.09 44.95,49.60 39.99,50.44"/>
    </edge>
    <edge id=":C_10" function="internal">
        <lane id=":C_10_0" index="0" speed="5.88" length="9.11" width="3.20" shape="39.99,44.04 42.61,43.67 44.17,42.56 44.68,40.72 44.13,38.13"/>
    </edge>
    <edge id=":C_11" function="internal">
        <lane id=":C_11_0" index="0" speed="13.89" length="19.47" width="3.20" shape="39.99,44.04 59.46,44.04"/>
        <lane id=":C_11_1" index="1" speed="13.89" length="19.47" width="3.20" shape="39.99,47.24 59.46,47.24"/>
    </edge>
    <edge id=":C_13" function="internal">
        <lane id=":C_13_0" index="0" speed="11.18" length="4.70" width="3.20" shape="39.99,47.24 44.64,47.95"/>
    </edge>
    <edge id=":C_15" function="internal">
        <lane id=":C_15_0" index="0" speed="11.18" length="16.36" width="3.20" shape="44.64,47.95 45.02,48.01 49.26,50.32 52.69,54.16 55.33,59.55"/>
    </edge>

    <edge id="C2E" from="C" to="E" priority="2">
        <lane id="C2E_0" index="0" speed="13.89" length="40.00" width="3.20" shape="59.46,44.04 99.46,44.04"/>
        <lane id="C2E_1" index="1" speed="13.89" length="40.00" width="3.20" shape="59.46,47.24 99.46,47.24"/>
    </edge>
    <edge id="C2N" from="C" to="N" priority="1">
        <lane id="C2N_0" index="0" speed="13.89" length="40.00" width="3.20" shape="55.33,59.55 69.00,97.13"/>
    </edge>
    <edge id="C2S" from="C" to="S" priority="1">
        <lane id="C2S_0" index="0" speed="13.89" length="40.00" width="3.20" shape="44.13,38.13 30.45,0.55"/>
    </edge>
    <edge id="C2W" from="C" to="W" priority="2">
        <lane id="C2W_0" index="0" speed="13.89" length="39.99" width="3.20" shape="39.99,53.64 0.00,53.64"/>
        <lane id="C2W_1" index="1" speed="13.89" length="39.99" width="3.20" shape="39.99,50.44 0.00,50.44"/>
    </edge>
    <edge id="E2C" from="E" to="C" priority="2">
        <lane id="E2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="99.46,53.64 59.46,53.64"/>
        <lane id="E2C_1" index="1" speed="13.89" length="40.00" width="3.20" shape="99.46,50.44 59.46,50.44"/>
    </edge>
    <edge id="N2C" from="N" to="C" priority="1">
        <lane id="N2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="66.00,98.23 52.32,60.64"/>
    </edge>
    <edge id="S2C" from="S" to="C" priority="1">
        <lane id="S2C_0" index="0" speed="13.89" length="40.00" width="3.20" shape="33.45,-0.55 47.14,37.04"/>
    </edge>
    <edge id="W2C" from="W" to="C" priority="2">
        <lane id="W2C_0" index="0" speed="13.89" length="39.99" width="3.20" shape="0.00,44.04 39.99,44.04"/>
        <lane id="W2C_1" index="1" speed="13.89" length="39.99" width="3.20" shape="0.00,47.24 39.99,47.24"/>
    </edge>

    <junction id="C" type="priority" x="49.73" y="48.84" incLanes="N2C_0 E2C_0 E2C_1 S2C_0 W2C_0 W2C_1" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_4_1 :C_14_0 :C_7_0 :C_8_0 :C_9_0 :C_10_0 :C_11_0 :C_11_1 :C_15_0" shape="50.82,61.19 56.83,59.00 56.49,57.51 56.52,56.91 56.68,56.40 56.97,55.98 57.39,55.66 57.95,55.43 58.64,55.29 59.46,55.24 59.46,42.44 55.94,42.15 54.41,41.78 53.05,41.27 51.85,40.60 50.81,39.80 49.92,38.84 49.20,37.74 48.64,36.49 42.63,38.68 42.97,40.17 42.94,40.77 42.78,41.28 42.49,41.70 42.06,42.02 41.51,42.25 40.82,42.39 39.99,42.44 39.99,55.24 43.52,55.53 45.05,55.90 46.41,56.41 47.61,57.08 48.65,57.88 49.53,58.84 50.26,59.94">
        <request index="0"  response="00000000110000" foes="00000000110000" cont="0"/>
        <request index="1"  response="11110001110000" foes="11111001110000" cont="0"/>
        <request index="2"  response="11100101110000" foes="11100101110000" cont="0"/>
        <request index="3"  response="00000000000000" foes="10000100000000" cont="0"/>
        <request index="4"  response="00000000000000" foes="10001100000111" cont="0"/>
        <request index="5"  response="00000000000000" foes="10001100000111" cont="0"/>
        <request index="6"  response="01110000000000" foes="01111100000110" cont="1"/>
        <request index="7"  response="01100000000000" foes="01100000000000" cont="0"/>
        <request index="8"  response="11100001111000" foes="11100001111100" cont="0"/>
        <request index="9"  response="11100001110010" foes="11100001110010" cont="0"/>
        <request index="10" response="00000000000000" foes="00000001000010" cont="0"/>
        <request index="11" response="00000000000000" foes="00001111000110" cont="0"/>
        <request index="12" response="00000000000000" foes="00001111000110" cont="0"/>
        <request index="13" response="00000000111000" foes="00001100111110" cont="1"/>
    </junction>
    <junction id="E" type="dead_end" x="99.46" y="48.84" incLanes="C2E_0 C2E_1" intLanes="" shape="99.46,48.84 99.46,42.44 99.46,48.84"/>
    <junction id="N" type="dead_end" x="67.50" y="97.68" incLanes="C2N_0" intLanes="" shape="67.50,97.68 70.51,96.59 67.50,97.68"/>
    <junction id="S" type="dead_end" x="31.95" y="0.00" incLanes="C2S_0" intLanes="" shape="31.95,0.00 28.94,1.09 31.95,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="48.84" incLanes="C2W_0 C2W_1" intLanes="" shape="0.00,48.84 0.00,55.24 0.00,48.84"/>

    <junction id=":C_14_0" type="internal" x="54.82" y="49.73" incLanes=":C_6_0 W2C_0 W2C_1" intLanes=":C_1_0 :C_2_0 :C_8_0 :C_9_0 :C_10_0 :C_11_0 :C_11_1"/>
    <junction id=":C_15_0" type="internal" x="44.64" y="47.95" incLanes=":C_13_0 E2C_0 E2C_1" intLanes=":C_1_0 :C_2_0 :C_3_0 :C_4_0 :C_4_1 :C_8_0 :C_9_0"/>

    <connection from="E2C" to="C2N" fromLane="0" toLane="0" via=":C_3_0" dir="r" state="M"/>
    <connection from="E2C" to="C2W" fromLane="0" toLane="0" via=":C_4_0" dir="s" state="M"/>
    <connection from="E2C" to="C2W" fromLane="1" toLane="1" via=":C_4_1" dir="s" state="M"/>
    <connection from="E2C" to="C2S" fromLane="1" toLane="0" via=":C_6_0" dir="l" state="m"/>
    <connection from="N2C" to="C2W" fromLane="0" toLane="0" via=":C_0_0" dir="r" state="m"/>
    <connection from="N2C" to="C2S" fromLane="0" toLane="0" via=":C_1_0" dir="s" state="m"/>
    <connection from="N2C" to="C2E" fromLane="0" toLane="1" via=":C_2_0" dir="l" state="m"/>
    <connection from="S2C" to="C2E" fromLane="0" toLane="0" via=":C_7_0" dir="r" state="m"/>
    <connection from="S2C" to="C2N" fromLane="0" toLane="0" via=":C_8_0" dir="s" state="m"/>
    <connection from="S2C" to="C2W" fromLane="0" toLane="1" via=":C_9_0" dir="l" state="m"/>
    <connection from="W2C" to="C2S" fromLane="0" toLane="0" via=":C_10_0" dir="r" state="M"/>
    <connection from="W2C" to="C2E" fromLane="0" toLane="0" via=":C_11_0" dir="s" state="M"/>
    <connection from="W2C" to="C2E" fromLane="1" toLane="1" via=":C_11_1" dir="s" state="M"/>
    <connection from="W2C" to="C2N" fromLane="1" toLane="0" via=":C_13_0" dir="l" state="m"/>

    <connection from=":C_0" to="C2W" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_1" to="C2S" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_2" to="C2E" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_3" to="C2N" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_4" to="C2W" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_4" to="C2W" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_6" to="C2S" fromLane="0" toLane="0" via=":C_14_0" dir="l" state="m"/>
    <connection from=":C_14" to="C2S" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":C_7" to="C2E" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_8" to="C2N" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_9" to="C2W" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_10" to="C2S" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_11" to="C2E" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_11" to="C2E" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_13" to="C2N" fromLane="0" toLane="0" via=":C_15_0" dir="l" state="m"/>
    <connection from=":C_15" to="C2N" fromLane="0" toLane="0" dir="l" state="M"/>

</net>
