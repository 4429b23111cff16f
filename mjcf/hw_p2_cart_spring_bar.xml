<!-- hw_p2_cart_spring_bar: cart on a wall spring carrying an inverted rigid bar hinged at O
     (spec hw_p2_cart_spring_bar.md). The notes' x-y plane is MuJoCo's x-z plane.
     Values are the suite's nominal set (M = 1.8, m = 0.6, a = 0.35, Ig = 0.0245, k = 15, g = 9.81);
     the harness writes each run's set into the compiled model. -->
<mujoco model="hw_p2_cart_spring_bar">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <!-- Wall spring, relaxed at x = 0. -->
      <joint name="x" type="slide" axis="1 0 0" stiffness="15" springref="0"/>
      <!-- The cart only translates: its rotational inertia is irrelevant but must be positive. -->
      <inertial pos="0 0 0" mass="1.8" diaginertia="1e-3 1e-3 1e-3"/>
      <geom type="box" size="0.15 0.08 0.05" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.8 1"/>
      <body name="bar" pos="0 0 0">
        <!-- Frame at O. Rotation about +y carries +z toward +x: th from the upward vertical,
             clockwise as drawn, positive toward +x. -->
        <joint name="th" type="hinge" axis="0 1 0" pos="0 0 0"/>
        <!-- Centre of gravity at distance a above O; Ig about the c.g. (only the y entry enters
             planar motion; Ig Ig Ig satisfies the triangle inequality). -->
        <inertial pos="0 0 0.35" mass="0.6" diaginertia="0.0245 0.0245 0.0245"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.7" size="0.015" contype="0" conaffinity="0" mass="0" rgba="0.8 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- F(t) on the cart, positive in +x; set at every RK4 stage by the control callback. -->
    <motor name="F" joint="x" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
