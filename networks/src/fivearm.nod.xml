<?xml version="1.0" encoding="UTF-8"?>
<!-- Held-out net (built after the controllers were tuned, to test them on a shape they were not tuned on): a five-arm junction, one-lane arms 72 degrees apart (20 streams); right_before_left. Arm nodes keep their direction from C; tools/build_networks.py sets their distance so that every approach and exit lane is exactly 40 m long. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="right_before_left"/>
    <node id="E" x="50.000" y="0.000"/>
    <node id="NE" x="15.451" y="47.553"/>
    <node id="NW" x="-40.451" y="29.389"/>
    <node id="SW" x="-40.451" y="-29.389"/>
    <node id="S" x="15.451" y="-47.553"/>
</nodes>
