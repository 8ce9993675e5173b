<?xml version="1.0" encoding="UTF-8"?>
<!-- Two junctions in a row on an east-west main road, their centres 100 m apart: A (type priority: the main road
     has right of way over A's side arms) and B (type allway_stop: everyone stops). Each has a side arm north and
     south. The arm nodes (W, E, NA, SA, NB, SB) keep their direction from their junction; tools/build_networks.py
     sets their distance so that every approach and exit lane at the border is exactly 40 m long. The link A-B
     (A2B, B2A) is not adjusted: it is what netconvert leaves of the 100 m between the two centres (85.6 m).
     Demand (ncl_sumo.demand): arrivals on the six border lanes; a route onto the link goes straight on at the other
     junction, so the link's four turning streams (B2A to A2NA/A2SA at A, A2B to B2NB/B2SB at B) carry no traffic. -->
<nodes>
    <node id="A" x="0.0" y="0.0" type="priority"/>
    <node id="B" x="100.0" y="0.0" type="allway_stop"/>
    <node id="W" x="-50.0" y="0.0"/>
    <node id="E" x="150.0" y="0.0"/>
    <node id="NA" x="0.0" y="50.0"/>
    <node id="SA" x="0.0" y="-50.0"/>
    <node id="NB" x="100.0" y="50.0"/>
    <node id="SB" x="100.0" y="-50.0"/>
</nodes>
