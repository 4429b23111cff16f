<!-- fin_p3_shopping_cart_reverse: a shopping cart moving in the horizontal plane (spec
     fin_p3_shopping_cart_reverse.md, notes 2.3.3 Problem 3). One body `cart` on slides X, Y along
     world x, y and a hinge psi about world z through its c.g. (the body origin). Body +x is the
     cart's x, positive backward (the direction of travel while pushed backward); z up, y = z x x.
     Inertial: mass m at the c.g. with diaginertia (I1, I2, I3) = (Ixx, Iyy, Izz); only I3 enters the
     planar motion. Gravity acts along -z, along no degree of freedom. Nominal values are parameter
     set `run_a` (m = 18 kg, I = diag(1.6, 2.05, 2.3) kg m^2, b = 0.35 m); the harness writes each
     run's set into the compiled model.
     Site `rear` is the centre of the rigid, non-steering rear axle at (b, 0, 0), behind the c.g.;
     the front casters exert no horizontal force and are not modelled.
     Not in this file: the no-side-slip axle (a nonholonomic velocity constraint, which MJCF cannot
     express) and the speed hold U = U0. The harness applies both through mjcb_passive at every RK4
     stage (module fin_p3_shopping_cart_reverse.rs): a lateral damper F_lat = -c v_lat at `rear`
     along body +y, v_lat the velocity of `rear` along body y, and a longitudinal force at `cg` along
     body x. In MuJoCo's own viewer the cart therefore moves freely. -->
<mujoco model="fin_p3_shopping_cart_reverse">
  <compiler angle="radian"/>
  <option timestep="1e-4" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <joint name="X" type="slide" axis="1 0 0" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <joint name="Y" type="slide" axis="0 1 0" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <joint name="psi" type="hinge" axis="0 0 1" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <inertial pos="0 0 0" mass="18" diaginertia="1.6 2.05 2.3"/>
      <!-- Drawn only (no contact, no mass: the inertial above is the cart's). -->
      <geom type="box" size="0.45 0.28 0.05" mass="0" contype="0" conaffinity="0" rgba="0.6 0.6 0.65 1"/>
      <site name="cg" pos="0 0 0" size="0.02" rgba="0.9 0.2 0.2 1"/>
      <site name="rear" pos="0.35 0 0" size="0.02" rgba="0.2 0.2 0.9 1"/>
    </body>
  </worldbody>
</mujoco>
