<?xml version='1.0' encoding='utf-8'?>
<routes>
  <vType id="cav" maxSpeed="4.420" speedDev="0" sigma="0" length="4.5" width="1.8" minGap="2.0" accel="2.0" decel="4.0" emergencyDecel="4.0" color="40,190,60" guiShape="passenger" />
  <vType id="aggressive" maxSpeed="6.980" speedDev="0" sigma="0" length="4.5" width="1.8" minGap="2.0" accel="2.0" decel="4.0" emergencyDecel="4.0" color="220,40,40" guiShape="passenger" />
  <vType id="normal" maxSpeed="4.420" speedDev="0" sigma="0" length="4.5" width="1.8" minGap="2.0" accel="2.0" decel="4.0" emergencyDecel="4.0" color="240,200,30" guiShape="passenger" />
  <vType id="conservative" maxSpeed="1.600" speedDev="0" sigma="0" length="4.5" width="1.8" minGap="2.0" accel="2.0" decel="4.0" emergencyDecel="4.0" color="60,120,230" guiShape="passenger" />
  <route id="r0" edges="N2C C2S" />
  <route id="r1" edges="N2C C2E" />
  <route id="r2" edges="E2C C2W" />
  <route id="r3" edges="S2C C2N" />
  <route id="r4" edges="S2C C2W" />
  <route id="r5" edges="W2C C2E" />
  <vehicle id="v0000" type="normal" route="r1" depart="0.9" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0001" type="conservative" route="r5" depart="6.6" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0002" type="normal" route="r5" depart="7.9" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0003" type="normal" route="r2" depart="8.2" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0004" type="conservative" route="r2" depart="8.4" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0005" type="conservative" route="r1" depart="11.1" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0006" type="conservative" route="r5" depart="11.5" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0007" type="conservative" route="r4" depart="12.6" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0008" type="conservative" route="r2" depart="15.0" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0009" type="conservative" route="r0" depart="15.3" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0010" type="conservative" route="r5" depart="22.7" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0011" type="conservative" route="r2" depart="23.1" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0012" type="conservative" route="r5" depart="24.2" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0013" type="normal" route="r5" depart="30.2" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0014" type="conservative" route="r0" depart="33.2" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0015" type="normal" route="r1" depart="34.8" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0016" type="conservative" route="r5" depart="39.4" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0017" type="conservative" route="r1" depart="44.1" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0018" type="aggressive" route="r5" depart="44.4" departLane="0" departPos="base" departSpeed="6.29" />
  <vehicle id="v0019" type="aggressive" route="r3" depart="47.7" departLane="0" departPos="base" departSpeed="6.29" />
  <vehicle id="v0020" type="normal" route="r1" depart="49.1" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0021" type="aggressive" route="r5" depart="50.6" departLane="0" departPos="base" departSpeed="6.29" />
  <vehicle id="v0022" type="aggressive" route="r5" depart="51.8" departLane="0" departPos="base" departSpeed="6.29" />
  <vehicle id="v0023" type="normal" route="r2" depart="56.9" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0024" type="conservative" route="r3" depart="65.3" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0025" type="normal" route="r1" depart="75.3" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0026" type="normal" route="r5" depart="86.3" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0027" type="normal" route="r3" depart="88.1" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0028" type="conservative" route="r4" depart="93.7" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0029" type="conservative" route="r2" depart="96.3" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0030" type="normal" route="r4" depart="96.9" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0031" type="conservative" route="r1" depart="97.5" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0032" type="normal" route="r4" depart="98.2" departLane="0" departPos="base" departSpeed="3.31" />
  <vehicle id="v0033" type="conservative" route="r0" depart="101.4" departLane="0" departPos="base" departSpeed="1.34" />
  <vehicle id="v0034" type="normal" route="r1" depart="116.0" departLane="0" departPos="base" departSpeed="3.31" />
</routes>