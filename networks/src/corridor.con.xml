<?xml version="1.0" encoding="UTF-8"?>
<!-- Every movement but U-turns at both junctions: 12 streams each (s straight, r right, l left). -->
<connections>
    <!-- junction A (priority) -->
    <connection from="W2A" to="A2B" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="W2A" to="A2SA" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="W2A" to="A2NA" fromLane="0" toLane="0"/>  <!-- l -->
    <connection from="B2A" to="A2W" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="B2A" to="A2NA" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="B2A" to="A2SA" fromLane="0" toLane="0"/>  <!-- l -->
    <connection from="NA2A" to="A2SA" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="NA2A" to="A2W" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="NA2A" to="A2B" fromLane="0" toLane="0"/>  <!-- l -->
    <connection from="SA2A" to="A2NA" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="SA2A" to="A2B" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="SA2A" to="A2W" fromLane="0" toLane="0"/>  <!-- l -->
    <!-- junction B (allway_stop) -->
    <connection from="A2B" to="B2E" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="A2B" to="B2SB" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="A2B" to="B2NB" fromLane="0" toLane="0"/>  <!-- l -->
    <connection from="E2B" to="B2A" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="E2B" to="B2NB" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="E2B" to="B2SB" fromLane="0" toLane="0"/>  <!-- l -->
    <connection from="NB2B" to="B2SB" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="NB2B" to="B2A" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="NB2B" to="B2E" fromLane="0" toLane="0"/>  <!-- l -->
    <connection from="SB2B" to="B2NB" fromLane="0" toLane="0"/>  <!-- s -->
    <connection from="SB2B" to="B2E" fromLane="0" toLane="0"/>  <!-- r -->
    <connection from="SB2B" to="B2A" fromLane="0" toLane="0"/>  <!-- l -->
</connections>
