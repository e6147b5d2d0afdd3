<!-- The obstacles of the cable_hoops example scene (cable_hoops.toml): two square hoops on posts in front of the
     robot, their openings facing along x, and a stand on the right that the cable hangs from. Each hoop is
     four bars that overlap at the corners, so each closes one handle (its loop runs through the four bars). -->
<mujoco model="cable_hoops">
  <default>
    <geom type="box" rgba="0.3 0.35 0.8 1" friction="0.3 0.005 0.0001" contype="1" conaffinity="1"/>
  </default>
  <worldbody>
    <body name="hoop_a" pos="0.22 0.52 0.32">
      <geom name="hoop_a_top" pos="0 0 0.1" size="0.012 0.112 0.012"/>
      <geom name="hoop_a_bottom" pos="0 0 -0.1" size="0.012 0.112 0.012"/>
      <geom name="hoop_a_near" pos="0 -0.1 0" size="0.012 0.012 0.112"/>
      <geom name="hoop_a_far" pos="0 0.1 0" size="0.012 0.012 0.112"/>
    </body>
    <body name="post_a" pos="0.22 0.52 0">
      <geom type="cylinder" fromto="0 0 -0.455 0 0 0.21" size="0.015" rgba="0.55 0.57 0.62 1"/>
    </body>
    <body name="hoop_b" pos="-0.14 0.52 0.4">
      <geom name="hoop_b_top" pos="0 0 0.1" size="0.012 0.112 0.012"/>
      <geom name="hoop_b_bottom" pos="0 0 -0.1" size="0.012 0.112 0.012"/>
      <geom name="hoop_b_near" pos="0 -0.1 0" size="0.012 0.012 0.112"/>
      <geom name="hoop_b_far" pos="0 0.1 0" size="0.012 0.012 0.112"/>
    </body>
    <body name="post_b" pos="-0.14 0.52 0">
      <geom type="cylinder" fromto="0 0 -0.455 0 0 0.29" size="0.015" rgba="0.55 0.57 0.62 1"/>
    </body>
    <body name="stand" pos="0.72 0.62 0">
      <geom pos="0 0 0.1" size="0.03 0.03 0.55" rgba="0.8 0.8 0.78 1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
