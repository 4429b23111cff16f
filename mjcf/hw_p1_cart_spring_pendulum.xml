<!-- hw_p1_cart_spring_pendulum: cart on a wall spring with an inverted point pendulum
     (spec hw_p1_cart_spring_pendulum.md). The notes' x-y plane is MuJoCo's x-z plane.
     Values are the suite's nominal set (M = 1.5, m = 0.4, L = 0.6, k = 12, g = 9.81). -->
<mujoco model="hw_p1_cart_spring_pendulum">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <!-- Wall spring, relaxed at x = 0. -->
      <joint name="x" type="slide" axis="1 0 0" stiffness="12" springref="0"/>
      <!-- The cart only translates: its rotational inertia is irrelevant but must be positive. -->
      <inertial pos="0 0 0" mass="1.5" diaginertia="1e-3 1e-3 1e-3"/>
      <geom type="box" size="0.15 0.08 0.05" contype="0" conaffinity="0" rgba="0.3 0.3 0.8 1"/>
      <body name="pendulum" pos="0 0 0">
        <!-- Rotation about +y carries +z toward +x: th from the upward vertical, positive toward +x. -->
        <joint name="th" type="hinge" axis="0 1 0" pos="0 0 0"/>
        <!-- Point mass at the rod tip; 1e-10 kg m^2 is 7e-10 of m L^2. The rod is massless. -->
        <inertial pos="0 0 0.6" mass="0.4" diaginertia="1e-10 1e-10 1e-10"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.6" size="0.01" contype="0" conaffinity="0" mass="0"/>
        <geom type="sphere" pos="0 0 0.6" size="0.04" contype="0" conaffinity="0" rgba="0.8 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- F(t) on the cart, positive in +x; set at every RK4 stage by the control callback. -->
    <motor name="F" joint="x" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
