<!-- lab1_spring_pendulum: point mass on a linear spring pinned at O (spec lab1_spring_pendulum.md).
     Polar model: hinge th about (0,-1,0) at the pivot, then slide r along the (turned) downward axis,
     so qpos = [th, r] puts the bob at (r sin th, 0, -r cos th). Nominal values are the `suite`
     parameter set (m = 2.3 kg, f = 0.8 Hz so k = m (2 pi f)^2 = 58.1122307 N/m, l0 = 0.75 m);
     the harness writes each run's set into the compiled model. -->
<mujoco model="lab1_spring_pendulum">
  <compiler angle="radian"/>
  <option timestep="1e-4" integrator="RK4" gravity="0 0 -9.8">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <site name="pivot" pos="0 0 0" size="0.02"/>
    <body name="bob" pos="0 0 0">
      <joint name="th" type="hinge" axis="0 -1 0" pos="0 0 0"/>
      <joint name="r" type="slide" axis="0 0 -1" stiffness="58.1122307" springref="0.75"/>
      <!-- Point mass: MuJoCo needs positive inertia; 1e-9 kg m^2 is 1e-9 / (m l0^2) = 8e-10 of m l0^2. -->
      <inertial pos="0 0 0" mass="2.3" diaginertia="1e-9 1e-9 1e-9"/>
      <geom type="sphere" size="0.05" contype="0" conaffinity="0" rgba="0.8 0.2 0.2 1"/>
      <site name="bob" pos="0 0 0" size="0.01"/>
    </body>
  </worldbody>
  <tendon>
    <!-- Drawn only: no stiffness, damping or limits, so it adds nothing to the dynamics. -->
    <spatial name="spring_visual" width="0.01">
      <site site="pivot"/>
      <site site="bob"/>
    </spatial>
  </tendon>
</mujoco>
