<?xml version="1.0" encoding="UTF-8"?>
<!-- Default network: one isolated four-approach unsignalized junction (SPEC §1).
     The arm nodes' distance is set by tools/build_networks.py so that every approach and exit lane is 40 m long. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="right_before_left"/>
    <node id="N" x="0.0" y="ARM"/>
    <node id="S" x="0.0" y="-ARM"/>
    <node id="E" x="ARM" y="0.0"/>
    <node id="W" x="-ARM" y="0.0"/>
</nodes>
