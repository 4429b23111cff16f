<!-- hw_p3_cart_elastic_pendulum: cart on a wall spring with a hanging spring (elastic) pendulum
     (spec hw_p3_cart_elastic_pendulum.md). The notes' x-y plane is MuJoCo's x-z plane.
     Polar pendulum: hinge th about (0,-1,0) at O, then slide r along the (turned) downward axis,
     so the mass sits at (x + r sin th, 0, -r cos th). Values are the suite's nominal set
     (M = 2.2, m = 0.35, k = 18, kp = 40, l0 = 0.5, g = 9.81); the harness writes each run's set
     into the compiled model. -->
<mujoco model="hw_p3_cart_elastic_pendulum">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <!-- Wall spring, relaxed at x = 0. -->
      <joint name="x" type="slide" axis="1 0 0" stiffness="18" springref="0"/>
      <!-- The cart only translates: its rotational inertia is irrelevant but must be positive. -->
      <inertial pos="0 0 0" mass="2.2" diaginertia="1e-3 1e-3 1e-3"/>
      <geom type="box" size="0.15 0.08 0.05" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.8 1"/>
      <site name="pivot" pos="0 0 0" size="0.02"/>
      <body name="bob" pos="0 0 0">
        <!-- Positive th (counter-clockwise as drawn, from the downward vertical) moves the mass toward +x. -->
        <joint name="th" type="hinge" axis="0 -1 0" pos="0 0 0"/>
        <!-- The pendulum spring: r is the distance O to m, relaxed at r = l0. -->
        <joint name="r" type="slide" axis="0 0 -1" stiffness="40" springref="0.5"/>
        <!-- Point mass: 1e-10 kg m^2 is 1e-10 / (m r^2) = 3e-9 of the hinge inertia at r = 0.3 m. -->
        <inertial pos="0 0 0" mass="0.35" diaginertia="1e-10 1e-10 1e-10"/>
        <geom type="sphere" size="0.04" contype="0" conaffinity="0" mass="0" rgba="0.8 0.2 0.2 1"/>
        <site name="bob" pos="0 0 0" size="0.01"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <!-- Drawn only: no stiffness, damping or limits, so it adds nothing to the dynamics. -->
    <spatial name="spring_visual" width="0.01">
      <site site="pivot"/>
      <site site="bob"/>
    </spatial>
  </tendon>
  <actuator>
    <!-- F(t) on the cart, positive in +x; set at every RK4 stage by the control callback. -->
    <motor name="F" joint="x" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
