<?xml version="1.0" encoding="UTF-8"?>
<!-- A four-arm right_before_left junction with two lanes per approach (and per exit).
     tools/build_networks.py sets the arm nodes' distance so that every approach and exit lane is exactly 40 m long. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="right_before_left"/>
    <node id="N" x="0.0" y="ARM"/>
    <node id="S" x="0.0" y="-ARM"/>
    <node id="E" x="ARM" y="0.0"/>
    <node id="W" x="-ARM" y="0.0"/>
</nodes>
