<!-- hw_p4_vertical_slider_pendulum: a block sliding in a smooth vertical guide, driven by a
     vertical force F(t), carrying an inverted point pendulum (massless rod L, point mass m)
     (spec hw_p4_vertical_slider_pendulum.md). Horizontal = MuJoCo +x, vertical (up) = +z.
     Values are the suite's nominal set (M = 1.6, m = 0.45, L = 0.55, g = 9.81); the harness
     writes each run's set into the compiled model. No floor exists: contacts are disabled. -->
<mujoco model="hw_p4_vertical_slider_pendulum">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="block" pos="0 0 0">
      <!-- The vertical guide: the slide joint supplies the horizontal reaction. x = qpos, positive up. -->
      <joint name="x" type="slide" axis="0 0 1"/>
      <!-- The block only translates: its rotational inertia is irrelevant but must be positive. -->
      <inertial pos="0 0 0" mass="1.6" diaginertia="1e-3 1e-3 1e-3"/>
      <geom type="box" size="0.08 0.08 0.08" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.8 1"/>
      <body name="pendulum" pos="0 0 0">
        <!-- Frame at O. Rotation about +y carries +z toward +x: th from the upward vertical,
             clockwise as drawn, positive toward +x. -->
        <joint name="th" type="hinge" axis="0 1 0" pos="0 0 0"/>
        <!-- Point mass at the rod tip; 1e-10 kg m^2 is 7e-10 of m L^2 = 0.136 kg m^2. The rod is massless. -->
        <inertial pos="0 0 0.55" mass="0.45" diaginertia="1e-10 1e-10 1e-10"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.01" contype="0" conaffinity="0" mass="0"/>
        <geom type="sphere" pos="0 0 0.55" size="0.04" contype="0" conaffinity="0" mass="0" rgba="0.8 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- F(t) on the block, vertical, positive up; set at every RK4 stage by the control callback. -->
    <motor name="F" joint="x" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
