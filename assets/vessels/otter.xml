<!--
  Parent hull of every bundled vessel class: Fossen's Otter USV (Maritime Robotics), hull only.
  A planar body on slide-x (east), slide-y (north) and hinge-z (yaw, counter-clockwise from east).
  Body frame: x forward, y to port, z up (MuJoCo); usv_mj.frames maps it to Fossen's FRD.
  usv_mj.model scales the geometry to each vessel class and writes mass and inertia from its typed
  parameters (usv_mj.vessels), then attaches one copy per vessel with a name prefix.
  Actuators hold only the shaft-speed lag (first-order, exact discretisation); they apply no force:
  thrust k n|n| is computed from their state `act` and applied with the hydrodynamics.
-->
<mujoco model="otter">
  <default>
    <geom contype="1" conaffinity="1" condim="3" friction="0.5 0.005 0.0001" density="0"/>
  </default>
  <worldbody>
    <body name="hull" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" damping="0" armature="0"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0" armature="0"/>
      <joint name="yaw" type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <inertial pos="0.2 0 0" mass="55" diaginertia="5.35 12.65 15.95"/>
      <!-- pontoons: L = 2.0 m, beam 0.25 m, centrelines at +-0.395 m -->
      <geom name="pontoon_port" type="box" pos="0 0.395 0.05" size="1.0 0.125 0.12" rgba="0.95 0.45 0.1 1"/>
      <geom name="pontoon_starboard" type="box" pos="0 -0.395 0.05" size="1.0 0.125 0.12" rgba="0.95 0.45 0.1 1"/>
      <geom name="deck" type="box" pos="0 0 0.2" size="0.55 0.54 0.03" rgba="0.2 0.2 0.22 1" contype="0" conaffinity="0"/>
      <geom name="mast" type="cylinder" pos="-0.2 0 0.45" size="0.03 0.25" rgba="0.8 0.8 0.8 1" contype="0" conaffinity="0"/>
      <site name="bow" pos="1.0 0 0.2" size="0.03"/>
      <camera name="chase" pos="-6 0 3" xyaxes="0 -1 0 0.45 0 0.9" mode="trackcom"/>
    </body>
  </worldbody>
  <actuator>
    <general name="n1" joint="yaw" gear="0" dyntype="filterexact" dynprm="0.1" gaintype="fixed" gainprm="0"
             ctrllimited="true" ctrlrange="-101.74 103.93" actlimited="true" actrange="-101.74 103.93"/>
    <general name="n2" joint="yaw" gear="0" dyntype="filterexact" dynprm="0.1" gaintype="fixed" gainprm="0"
             ctrllimited="true" ctrlrange="-101.74 103.93" actlimited="true" actrange="-101.74 103.93"/>
  </actuator>
</mujoco>
