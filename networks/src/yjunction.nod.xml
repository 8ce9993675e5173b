<?xml version="1.0" encoding="UTF-8"?>
<!-- Held-out net (built after the controllers were tuned, to test them on a shape they were not tuned on): a Y-junction, three one-lane arms 120 degrees apart, so that every movement is a turn (60 degrees right or left); right_before_left, as the default net. Arm nodes keep their direction from C; tools/build_networks.py sets their distance so that every approach and exit lane is exactly 40 m long. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="right_before_left"/>
    <node id="N" x="0.000" y="50.000"/>
    <node id="SW" x="-43.301" y="-25.000"/>
    <node id="SE" x="43.301" y="-25.000"/>
</nodes>
