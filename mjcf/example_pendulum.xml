<!-- example_pendulum: a simple pendulum, the suite's teaching example (not a course system; see
     CONTRIBUTING.md). A point bob of mass m on a massless rod of length L, pinned at the origin,
     swinging in the x-z plane. Values are the `nominal` parameter set (m = 0.73, L = 0.61,
     g = 9.81); the harness writes each run's set into the compiled model. -->
<mujoco model="example_pendulum">
  <compiler angle="radian"/>
  <!-- Validation settings (DESIGN.md): RK4, MuJoCo's energy on, no contacts, gravity along -z. -->
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <site name="pivot" pos="0 0 0" size="0.02"/>
    <body name="bob" pos="0 0 0">
      <!-- Rotation about -y carries -z toward +x: th from the downward vertical, positive
           toward +x, so the bob is at (L sin th, 0, -L cos th). -->
      <joint name="th" type="hinge" axis="0 -1 0" pos="0 0 0"/>
      <!-- Point mass at the rod's end. MuJoCo needs positive inertia: 1e-10 kg m^2 is
           1e-10 / (m L^2) = 3.7e-10 of the bob's m L^2 = 0.272 kg m^2 about the pivot. -->
      <inertial pos="0 0 -0.61" mass="0.73" diaginertia="1e-10 1e-10 1e-10"/>
      <!-- Drawn only: with an explicit <inertial>, geoms add no mass. -->
      <geom type="capsule" fromto="0 0 0 0 0 -0.61" size="0.005" contype="0" conaffinity="0"/>
      <geom type="sphere" pos="0 0 -0.61" size="0.03" contype="0" conaffinity="0" rgba="0.8 0.2 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
