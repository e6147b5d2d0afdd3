<!-- The obstacles of the hose_gate example scene (hose_gate.toml): a gate of two pillars and a beam standing on the
     floor in front of the robot, and a stand on the left that the hose hangs from. The floor itself is the scene's
     (z = -0.445); the pillars reach 1 cm into it, so the gate and the floor close one handle. -->
<mujoco model="hose_gate">
  <default>
    <geom rgba="0.55 0.57 0.62 0.6" friction="0.01 0.005 0.0001" contype="1" conaffinity="1"/>
  </default>
  <worldbody>
    <body name="pillar_a" pos="-0.52 0.62 0">
      <geom type="cylinder" fromto="0 0 -0.455 0 0 0.36" size="0.035"/>
    </body>
    <body name="pillar_b" pos="-0.08 0.62 0">
      <geom type="cylinder" fromto="0 0 -0.455 0 0 0.36" size="0.035"/>
    </body>
    <body name="beam" pos="-0.30 0.62 0.38">
      <geom type="box" size="0.27 0.035 0.03"/>
    </body>
    <body name="stand" pos="-0.78 0.85 0">
      <geom type="box" pos="0 0 -0.2" size="0.03 0.03 0.25" rgba="0.8 0.8 0.78 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
