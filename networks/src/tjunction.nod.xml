<?xml version="1.0" encoding="UTF-8"?>
<!-- Second test network: a T-junction with a priority major road (east-west) and a minor road from the south. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="E" x="ARM" y="0.0"/>
    <node id="W" x="-ARM" y="0.0"/>
    <node id="S" x="0.0" y="-ARM"/>
</nodes>
