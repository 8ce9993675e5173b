<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T19:18:14.783631+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmp194zwgkd/corridor.nod.xml"/>
        <edge-files value="/work/main/networks/src/corridor.edg.xml"/>
        <connection-files value="/work/main/networks/src/corridor.con.xml"/>
    </input>

    <output>
        <output-file value="/work/main/networks/corridor.net.xml"/>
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

    <location netOffset="47.20,47.20" convBoundary="0.00,0.00,194.40,94.40" origBoundary="-47.20,-47.20,147.20,47.20" projParameter="!"/>

    <edge id=":A_0" function="internal">
        <lane id=":A_0_0" index="0" speed="6.51" length="9.03" width="3.20" shape="45.60,54.40 45.25,51.95 44.20,50.20 42.45,49.15 40.00,48.80"/>
    </edge>
    <edge id=":A_1" function="internal">
        <lane id=":A_1_0" index="0" speed="13.89" length="14.40" width="3.20" shape="45.60,54.40 45.60,40.00"/>
    </edge>
    <edge id=":A_2" function="internal">
        <lane id=":A_2_0" index="0" speed="8.00" length="14.19" width="3.20" shape="45.60,54.40 46.15,50.55 47.80,47.80 50.55,46.15 54.40,45.60"/>
    </edge>
    <edge id=":A_3" function="internal">
        <lane id=":A_3_0" index="0" speed="6.51" length="9.03" width="3.20" shape="54.40,48.80 51.95,49.15 50.20,50.20 49.15,51.95 48.80,54.40"/>
    </edge>
    <edge id=":A_4" function="internal">
        <lane id=":A_4_0" index="0" speed="13.89" length="14.40" width="3.20" shape="54.40,48.80 40.00,48.80"/>
    </edge>
    <edge id=":A_5" function="internal">
        <lane id=":A_5_0" index="0" speed="8.00" length="4.07" width="3.20" shape="54.40,48.80 50.55,48.25 50.40,48.16"/>
    </edge>
    <edge id=":A_12" function="internal">
        <lane id=":A_12_0" index="0" speed="8.00" length="10.13" width="3.20" shape="50.40,48.16 47.80,46.60 46.15,43.85 45.60,40.00"/>
    </edge>
    <edge id=":A_6" function="internal">
        <lane id=":A_6_0" index="0" speed="6.51" length="9.03" width="3.20" shape="48.80,40.00 49.15,42.45 50.20,44.20 51.95,45.25 54.40,45.60"/>
    </edge>
    <edge id=":A_7" function="internal">
        <lane id=":A_7_0" index="0" speed="13.89" length="14.40" width="3.20" shape="48.80,40.00 48.80,54.40"/>
    </edge>
    <edge id=":A_8" function="internal">
        <lane id=":A_8_0" index="0" speed="8.00" length="14.19" width="3.20" shape="48.80,40.00 48.25,43.85 46.60,46.60 43.85,48.25 40.00,48.80"/>
    </edge>
    <edge id=":A_9" function="internal">
        <lane id=":A_9_0" index="0" speed="6.51" length="9.03" width="3.20" shape="40.00,45.60 42.45,45.25 44.20,44.20 45.25,42.45 45.60,40.00"/>
    </edge>
    <edge id=":A_10" function="internal">
        <lane id=":A_10_0" index="0" speed="13.89" length="14.40" width="3.20" shape="40.00,45.60 54.40,45.60"/>
    </edge>
    <edge id=":A_11" function="internal">
        <lane id=":A_11_0" index="0" speed="8.00" length="4.07" width="3.20" shape="40.00,45.60 43.85,46.15 44.00,46.24"/>
    </edge>
    <edge id=":A_13" function="internal">
        <lane id=":A_13_0" index="0" speed="8.00" length="10.13" width="3.20" shape="44.00,46.24 46.60,47.80 48.25,50.55 48.80,54.40"/>
    </edge>
    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="6.51" length="9.03" width="3.20" shape="145.60,54.40 145.25,51.95 144.20,50.20 142.45,49.15 140.00,48.80"/>
    </edge>
    <edge id=":B_1" function="internal">
        <lane id=":B_1_0" index="0" speed="13.89" length="14.40" width="3.20" shape="145.60,54.40 145.60,40.00"/>
    </edge>
    <edge id=":B_2" function="internal">
        <lane id=":B_2_0" index="0" speed="8.00" length="14.19" width="3.20" shape="145.60,54.40 146.15,50.55 147.80,47.80 150.55,46.15 154.40,45.60"/>
    </edge>
    <edge id=":B_3" function="internal">
        <lane id=":B_3_0" index="0" speed="6.51" length="9.03" width="3.20" shape="154.40,48.80 151.95,49.15 150.20,50.20 149.15,51.95 148.80,54.40"/>
    </edge>
    <edge id=":B_4" function="internal">
        <lane id=":B_4_0" index="0" speed="13.89" length="14.40" width="3.20" shape="154.40,48.80 140.00,48.80"/>
    </edge>
    <edge id=":B_5" function="internal">
        <lane id=":B_5_0" index="0" speed="8.00" length="14.19" width="3.20" shape="154.40,48.80 150.55,48.25 147.80,46.60 146.15,43.85 145.60,40.00"/>
    </edge>
    <edge id=":B_6" function="internal">
        <lane id=":B_6_0" index="0" speed="6.51" length="9.03" width="3.20" shape="148.80,40.00 149.15,42.45 150.20,44.20 151.95,45.25 154.40,45.60"/>
    </edge>
    <edge id=":B_7" function="internal">
        <lane id=":B_7_0" index="0" speed="13.89" length="14.40" width="3.20" shape="148.80,40.00 148.80,54.40"/>
    </edge>
    <edge id=":B_8" function="internal">
        <lane id=":B_8_0" index="0" speed="8.00" length="14.19" width="3.20" shape="148.80,40.00 148.25,43.85 146.60,46.60 143.85,48.25 140.00,48.80"/>
    </edge>
    <edge id=":B_9" function="internal">
        <lane id=":B_9_0" index="0" speed="6.51" length="9.03" width="3.20" shape="140.00,45.60 142.45,45.25 144.20,44.20 145.25,42.45 145.60,40.00"/>
    </edge>
    <edge id=":B_10" function="internal">
        <lane id=":B_10_0" index="0" speed="13.89" length="14.40" width="3.20" shape="140.00,45.60 154.40,45.60"/>
    </edge>
    <edge id=":B_11" function="internal">
        <lane id=":B_11_0" index="0" speed="8.00" length="14.19" width="3.20" shape="140.00,45.60 143.85,46.15 146.60,47.80 148.25,50.55 148.80,54.40"/>
    </edge>

    <edge id="A2B" from="A" to="B" priority="2">
        <lane id="A2B_0" index="0" speed="13.89" length="85.60" width="3.20" shape="54.40,45.60 140.00,45.60"/>
    </edge>
    <edge id="A2NA" from="A" to="NA" priority="1">
        <lane id="A2NA_0" index="0" speed="13.89" length="40.00" width="3.20" shape="48.80,54.40 48.80,94.40"/>
    </edge>
    <edge id="A2SA" from="A" to="SA" priority="1">
        <lane id="A2SA_0" index="0" speed="13.89" length="40.00" width="3.20" shape="45.60,40.00 45.60,0.00"/>
    </edge>
    <edge id="A2W" from="A" to="W" priority="2">
        <lane id="A2W_0" index="0" speed="13.89" length="40.00" width="3.20" shape="40.00,48.80 0.00,48.80"/>
    </edge>
    <edge id="B2A" from="B" to="A" priority="2">
        <lane id="B2A_0" index="0" speed="13.89" length="85.60" width="3.20" shape="140.00,48.80 54.40,48.80"/>
    </edge>
    <edge id="B2E" from="B" to="E" priority="2">
        <lane id="B2E_0" index="0" speed="13.89" length="40.00" width="3.20" shape="154.40,45.60 194.40,45.60"/>
    </edge>
    <edge id="B2NB" from="B" to="NB" priority="1">
        <lane id="B2NB_0" index="0" speed="13.89" length="40.00" width="3.20" shape="148.80,54.40 148.80,94.40"/>
    </edge>
    <edge id="B2SB" from="B" to="SB" priority="1">
        <lane id="B2SB_0" index="0" speed="13.89" length="40.00" width="3.20" shape="145.60,40.00 145.60,0.00"/>
    </edge>
    <edge id="E2B" from="E" to="B" priority="2">
        <lane id="E2B_0" index="0" speed="13.89" length="40.00" width="3.20" shape="194.40,48.80 154.40,48.80"/>
    </edge>
    <edge id="NA2A" from="NA" to="A" priority="1">
        <lane id="NA2A_0" index="0" speed="13.89" length="40.00" width="3.20" shape="45.60,94.40 45.60,54.40"/>
    </edge>
    <edge id="NB2B" from="NB" to="B" priority="1">
        <lane id="NB2B_0" index="0" speed="13.89" length="40.00" width="3.20" shape="145.60,94.40 145.60,54.40"/>
    </edge>
    <edge id="SA2A" from="SA" to="A" priority="1">
        <lane id="SA2A_0" index="0" speed="13.89" length="40.00" width="3.20" shape="48.80,0.00 48.80,40.00"/>
    </edge>
    <edge id="SB2B" from="SB" to="B" priority="1">
        <lane id="SB2B_0" index="0" speed="13.89" length="40.00" width="3.20" shape="148.80,0.00 148.80,40.00"/>
    </edge>
    <edge id="W2A" from="W" to="A" priority="2">
        <lane id="W2A_0" index="0" speed="13.89" length="40.00" width="3.20" shape="0.00,45.60 40.00,45.60"/>
    </edge>

    <junction id="A" type="priority" x="47.20" y="47.20" incLanes="NA2A_0 B2A_0 SA2A_0 W2A_0" intLanes=":A_0_0 :A_1_0 :A_2_0 :A_3_0 :A_4_0 :A_12_0 :A_6_0 :A_7_0 :A_8_0 :A_9_0 :A_10_0 :A_13_0" shape="44.00,54.40 50.40,54.40 50.60,52.82 50.84,52.18 51.19,51.63 51.63,51.19 52.18,50.84 52.82,50.60 53.56,50.45 54.40,50.40 54.40,44.00 52.82,43.80 52.18,43.56 51.63,43.21 51.19,42.77 50.84,42.22 50.60,41.58 50.45,40.84 50.40,40.00 44.00,40.00 43.80,41.58 43.56,42.22 43.21,42.77 42.77,43.21 42.22,43.56 41.58,43.80 40.84,43.95 40.00,44.00 40.00,50.40 41.58,50.60 42.22,50.84 42.77,51.19 43.21,51.63 43.56,52.18 43.80,52.82 43.95,53.56">
        <request index="0"  response="000000010000" foes="000100010000" cont="0"/>
        <request index="1"  response="111000110000" foes="111100110000" cont="0"/>
        <request index="2"  response="110111110000" foes="110111110000" cont="0"/>
        <request index="3"  response="000000000000" foes="100010000000" cont="0"/>
        <request index="4"  response="000000000000" foes="100110000111" cont="0"/>
        <request index="5"  response="111000000000" foes="111110000110" cont="1"/>
        <request index="6"  response="010000000000" foes="010000000100" cont="0"/>
        <request index="7"  response="110000111000" foes="110000111100" cont="0"/>
        <request index="8"  response="110000110011" foes="110000110111" cont="0"/>
        <request index="9"  response="000000000000" foes="000000100010" cont="0"/>
        <request index="10" response="000000000000" foes="000111100110" cont="0"/>
        <request index="11" response="000000011000" foes="000110111110" cont="1"/>
    </junction>
    <junction id="B" type="allway_stop" x="147.20" y="47.20" incLanes="NB2B_0 E2B_0 SB2B_0 A2B_0" intLanes=":B_0_0 :B_1_0 :B_2_0 :B_3_0 :B_4_0 :B_5_0 :B_6_0 :B_7_0 :B_8_0 :B_9_0 :B_10_0 :B_11_0" shape="144.00,54.40 150.40,54.40 150.60,52.82 150.84,52.18 151.19,51.63 151.63,51.19 152.18,50.84 152.82,50.60 153.56,50.45 154.40,50.40 154.40,44.00 152.82,43.80 152.18,43.56 151.63,43.21 151.19,42.77 150.84,42.22 150.60,41.58 150.45,40.84 150.40,40.00 144.00,40.00 143.80,41.58 143.56,42.22 143.21,42.77 142.77,43.21 142.22,43.56 141.58,43.80 140.84,43.95 140.00,44.00 140.00,50.40 141.58,50.60 142.22,50.84 142.77,51.19 143.21,51.63 143.56,52.18 143.80,52.82 143.95,53.56">
        <request index="0"  response="000100010000" foes="000100010000" cont="0"/>
        <request index="1"  response="111100110000" foes="111100110000" cont="0"/>
        <request index="2"  response="110111110000" foes="110111110000" cont="0"/>
        <request index="3"  response="100010000000" foes="100010000000" cont="0"/>
        <request index="4"  response="100110000111" foes="100110000111" cont="0"/>
        <request index="5"  response="011110000110" foes="111110000110" cont="0"/>
        <request index="6"  response="010000000100" foes="010000000100" cont="0"/>
        <request index="7"  response="110000111100" foes="110000111100" cont="0"/>
        <request index="8"  response="110000110011" foes="110000110111" cont="0"/>
        <request index="9"  response="000000100010" foes="000000100010" cont="0"/>
        <request index="10" response="000111100110" foes="000111100110" cont="0"/>
        <request index="11" response="000110111110" foes="000110111110" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="194.40" y="47.20" incLanes="B2E_0" intLanes="" shape="194.40,47.20 194.40,44.00 194.40,47.20"/>
    <junction id="NA" type="dead_end" x="47.20" y="94.40" incLanes="A2NA_0" intLanes="" shape="47.20,94.40 50.40,94.40 47.20,94.40"/>
    <junction id="NB" type="dead_end" x="147.20" y="94.40" incLanes="B2NB_0" intLanes="" shape="147.20,94.40 150.40,94.40 147.20,94.40"/>
    <junction id="SA" type="dead_end" x="47.20" y="0.00" incLanes="A2SA_0" intLanes="" shape="47.20,0.00 44.00,0.00 47.20,0.00"/>
    <junction id="SB" type="dead_end" x="147.20" y="0.00" incLanes="B2SB_0" intLanes="" shape="147.20,0.00 144.00,0.00 147.20,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="47.20" incLanes="A2W_0" intLanes="" shape="0.00,47.20 0.00,50.40 0.00,47.20"/>

    <junction id=":A_12_0" type="internal" x="50.40" y="48.16" incLanes=":A_5_0 W2A_0" intLanes=":A_1_0 :A_2_0 :A_7_0 :A_8_0 :A_9_0 :A_10_0"/>
    <junction id=":A_13_0" type="internal" x="44.00" y="46.24" incLanes=":A_11_0 B2A_0" intLanes=":A_1_0 :A_2_0 :A_3_0 :A_4_0 :A_7_0 :A_8_0"/>

    <connection from="A2B" to="B2SB" fromLane="0" toLane="0" via=":B_9_0" dir="r" state="w"/>
    <connection from="A2B" to="B2E" fromLane="0" toLane="0" via=":B_10_0" dir="s" state="w"/>
    <connection from="A2B" to="B2NB" fromLane="0" toLane="0" via=":B_11_0" dir="l" state="w"/>
    <connection from="B2A" to="A2NA" fromLane="0" toLane="0" via=":A_3_0" dir="r" state="M"/>
    <connection from="B2A" to="A2W" fromLane="0" toLane="0" via=":A_4_0" dir="s" state="M"/>
    <connection from="B2A" to="A2SA" fromLane="0" toLane="0" via=":A_5_0" dir="l" state="m"/>
    <connection from="E2B" to="B2NB" fromLane="0" toLane="0" via=":B_3_0" dir="r" state="w"/>
    <connection from="E2B" to="B2A" fromLane="0" toLane="0" via=":B_4_0" dir="s" state="w"/>
    <connection from="E2B" to="B2SB" fromLane="0" toLane="0" via=":B_5_0" dir="l" state="w"/>
    <connection from="NA2A" to="A2W" fromLane="0" toLane="0" via=":A_0_0" dir="r" state="m"/>
    <connection from="NA2A" to="A2SA" fromLane="0" toLane="0" via=":A_1_0" dir="s" state="m"/>
    <connection from="NA2A" to="A2B" fromLane="0" toLane="0" via=":A_2_0" dir="l" state="m"/>
    <connection from="NB2B" to="B2A" fromLane="0" toLane="0" via=":B_0_0" dir="r" state="w"/>
    <connection from="NB2B" to="B2SB" fromLane="0" toLane="0" via=":B_1_0" dir="s" state="w"/>
    <connection from="NB2B" to="B2E" fromLane="0" toLane="0" via=":B_2_0" dir="l" state="w"/>
    <connection from="SA2A" to="A2B" fromLane="0" toLane="0" via=":A_6_0" dir="r" state="m"/>
    <connection from="SA2A" to="A2NA" fromLane="0" toLane="0" via=":A_7_0" dir="s" state="m"/>
    <connection from="SA2A" to="A2W" fromLane="0" toLane="0" via=":A_8_0" dir="l" state="m"/>
    <connection from="SB2B" to="B2E" fromLane="0" toLane="0" via=":B_6_0" dir="r" state="w"/>
    <connection from="SB2B" to="B2NB" fromLane="0" toLane="0" via=":B_7_0" dir="s" state="w"/>
    <connection from="SB2B" to="B2A" fromLane="0" toLane="0" via=":B_8_0" dir="l" state="w"/>
    <connection from="W2A" to="A2SA" fromLane="0" toLane="0" via=":A_9_0" dir="r" state="M"/>
    <connection from="W2A" to="A2B" fromLane="0" toLane="0" via=":A_10_0" dir="s" state="M"/>
    <connection from="W2A" to="A2NA" fromLane="0" toLane="0" via=":A_11_0" dir="l" state="m"/>

    <connection from=":A_0" to="A2W" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A_1" to="A2SA" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A_2" to="A2B" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":A_3" to="A2NA" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A_4" to="A2W" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A_5" to="A2SA" fromLane="0" toLane="0" via=":A_12_0" dir="l" state="m"/>
    <connection from=":A_12" to="A2SA" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":A_6" to="A2B" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A_7" to="A2NA" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A_8" to="A2W" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":A_9" to="A2SA" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":A_10" to="A2B" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":A_11" to="A2NA" fromLane="0" toLane="0" via=":A_13_0" dir="l" state="m"/>
    <connection from=":A_13" to="A2NA" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":B_0" to="B2A" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B_1" to="B2SB" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_2" to="B2E" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":B_3" to="B2NB" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B_4" to="B2A" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_5" to="B2SB" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":B_6" to="B2E" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B_7" to="B2NB" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_8" to="B2A" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":B_9" to="B2SB" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":B_10" to="B2E" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_11" to="B2NB" fromLane="0" toLane="0" dir="l" state="M"/>

</net>
