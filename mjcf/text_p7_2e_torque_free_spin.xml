<!-- text_p7_2e_torque_free_spin: a rigid body spinning torque-free about principal axis 1 after an
     angular impulse about axis 2 (spec text_p7_2e_torque_free_spin.md, textbook problem 7.2 e).
     One body held at its centre of mass by a frictionless ball joint (nq = 4, nv = 3), no gravity,
     no contacts: no moment acts about the centre of mass. The inertial has no quat, so the body
     x, y, z axes are principal axes 1, 2, 3; MuJoCo 2.2.2's ball-joint qvel is the body-frame
     angular velocity (p, q, r). Nominal values are parameter set `major` (I1 = 0.32, I2 = 0.21,
     I3 = 0.26 kg m^2, mass 2.5 kg); the harness writes each run's set into the compiled model. The
     impulse is the initial velocity qvel = (Omega, Imp/I2, 0), the notes' initial conditions. -->
<mujoco model="text_p7_2e_torque_free_spin">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 0">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="body" pos="0 0 0">
      <joint name="ball" type="ball" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <inertial pos="0 0 0" mass="2.5" diaginertia="0.32 0.21 0.26"/>
      <!-- Drawn only (no contact, no mass: the inertial above is the body's). -->
      <geom type="box" size="0.12 0.2 0.16" mass="0" contype="0" conaffinity="0" rgba="0.3 0.5 0.8 1"/>
      <site name="axis1" pos="0.2 0 0" size="0.02" rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>
</mujoco>
