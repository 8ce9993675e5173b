<?xml version="1.0" encoding="UTF-8"?>
<!-- A four-arm junction whose roads meet at 70° (not 90°): a two-lane main road east-west (two lanes per direction,
     priority 2) and a one-lane minor road north-south at 70° to it (priority 1). Junction type priority: the main
     road has right of way, the minor road yields (SUMO's foe relations, the same as netconvert's default for
     unequal road priorities).
     Arm nodes keep their direction from C; tools/build_networks.py sets their distance so that every approach and
     exit lane is exactly 40 m long (cos 70° = 0.34202, sin 70° = 0.93969). -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="E" x="50.0" y="0.0"/>
    <node id="W" x="-50.0" y="0.0"/>
    <node id="N" x="17.101" y="46.985"/>
    <node id="S" x="-17.101" y="-46.985"/>
</nodes>
