<!-- mid_p2_rolling_disk_slot_spring: a disk (M, I, R) rolling without slip on horizontal ground,
     with a straight frictionless slot along a diameter in which a point slider m moves, held to
     the disk centre by a spring k relaxed at x = 0; a torque tau(t) drives the disk
     (spec mid_p2_rolling_disk_slot_spring.md, "MuJoCo model notes"). The notes' drawing plane
     (x right, y up) is MuJoCo's x-z plane. Values are the suite's set `nominal`
     (M = 3.2, I = 0.29, R = 0.45, m = 0.35, k = 85, g = 9.81); the harness writes each run's
     set into the compiled model. -->
<mujoco model="mid_p2_rolling_disk_slot_spring">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <!-- The disk centre at height R above the ground (z = 0). -->
    <body name="disk" pos="0 0 0.45">
      <!-- xc: the centre's horizontal translation. First in the body, so its axis stays
           horizontal in the world while the body turns. -->
      <joint name="xc" type="slide" axis="1 0 0"/>
      <!-- th: the disk's rotation. A positive rotation about +y turns +z toward +x, clockwise
           as drawn (the notes' th sense); rolling without slip carries the centre to +x. -->
      <joint name="th" type="hinge" axis="0 1 0" pos="0 0 0"/>
      <!-- Mass M at the centre; I about the axis (only the y entry enters planar motion;
           I I I satisfies the triangle inequality). -->
      <inertial pos="0 0 0" mass="3.2" diaginertia="0.29 0.29 0.29"/>
      <geom type="cylinder" fromto="0 -0.03 0 0 0.03 0" size="0.45" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.8 0.6"/>
      <geom type="box" size="0.015 0.035 0.45" contype="0" conaffinity="0" mass="0" rgba="1 1 1 1"/>
      <!-- The slider in the diametral slot: its frame at the disk centre, turning with the disk. -->
      <body name="slider" pos="0 0 0">
        <!-- x: the slider's signed distance from the centre along the slot. Its axis is the
             body's +z, which at th = 0 points up and turns with the disk: e = (sin th, cos th)
             in the drawing plane. The spring between the slider and the centre, relaxed at
             x = 0, is this joint's own stiffness. -->
        <joint name="x" type="slide" axis="0 0 1" stiffness="85" springref="0"/>
        <!-- Point mass m with a tiny positive inertia (it turns with the disk, so any real
             inertia would add to I). -->
        <inertial pos="0 0 0" mass="0.35" diaginertia="1e-10 1e-10 1e-10"/>
        <geom type="sphere" size="0.03" contype="0" conaffinity="0" mass="0" rgba="0.8 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- Rolling without slip, xc = R th (polycoef: xc = 0 + R th, the spec's form). MuJoCo
         equality constraints are soft. Stiffened: solimp at MuJoCo's largest impedance,
         d = 0.9999 at every violation (dmin = dmax); time constant 0.002 s = 2 x the timestep,
         critically damped. MuJoCo's refsafe raises any time constant below 2 x timestep to
         2 x timestep, so at a coarser timestep the constraint is as stiff as that step allows
         (tc = 2h). -->
    <joint name="rolling" joint1="xc" joint2="th" polycoef="0 0.45 0 0 0" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
  <actuator>
    <!-- tau(t) on the disk, positive in the th sense; set at every RK4 stage by the control callback. -->
    <motor name="tau" joint="th" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
