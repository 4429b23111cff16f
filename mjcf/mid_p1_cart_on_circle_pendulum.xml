<!-- mid_p1_cart_on_circle_pendulum: a point cart M on a circle of radius R about a fixed centre O,
     carrying an inverted point pendulum (massless rod L, bob m) hinged at the cart
     (spec mid_p1_cart_on_circle_pendulum.md). The notes' drawing plane (x right, y up) is MuJoCo's
     x-z plane; a hinge about +y carries +z toward +x, clockwise as drawn, so th and ph keep the notes'
     signs. The hinge at O keeps the cart on the circle bilaterally (N of either sign); no contact.
     Values are the suite's nominal set (M = 2.4, m = 0.65, R = 1.3, L = 0.55, g = 9.81). -->
<mujoco model="mid_p1_cart_on_circle_pendulum">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <geom name="circle" type="cylinder" fromto="0 -0.05 0 0 0.05 0" size="1.25" contype="0" conaffinity="0" rgba="0.7 0.7 0.7 0.4"/>
    <body name="cart" pos="0 0 0">
      <!-- th: the line O->cart from the upward vertical, clockwise as drawn. -->
      <joint name="th" type="hinge" axis="0 1 0" pos="0 0 0"/>
      <!-- Point mass at R on the body's +z (O->cart); 1e-10 kg m^2 is 2.5e-11 of M R^2 = 4.06. -->
      <inertial pos="0 0 1.3" mass="2.4" diaginertia="1e-10 1e-10 1e-10"/>
      <geom type="box" pos="0 0 1.3" size="0.1 0.06 0.05" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.8 1"/>
      <!-- Site at O on the cart body: a force sensor here reads the world-on-cart force (z: along O->cart). -->
      <site name="O" pos="0 0 0" size="0.02"/>
      <body name="pendulum" pos="0 0 1.3">
        <!-- ph: the rod from the outward radial line, same sense; ph = 0 is upright (inverted). -->
        <joint name="ph" type="hinge" axis="0 1 0" pos="0 0 0"/>
        <!-- Point mass at the rod tip; 1e-10 kg m^2 is 5.1e-10 of m L^2 = 0.197. The rod is massless. -->
        <inertial pos="0 0 0.55" mass="0.65" diaginertia="1e-10 1e-10 1e-10"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.55" size="0.01" contype="0" conaffinity="0" mass="0"/>
        <geom type="sphere" pos="0 0 0.55" size="0.04" contype="0" conaffinity="0" mass="0" rgba="0.8 0.2 0.2 1"/>
        <!-- Site at the pivot on the pendulum body: a force sensor here reads the cart-on-pendulum
             force (z: along the rod, pivot->bob). -->
        <site name="pivot" pos="0 0 0" size="0.02"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <!-- Reaction outputs for T and N (the harness reads N from world_on_cart as a monitor).
         Both trigger mj_rnePostConstraint in 2.2.2 and do not change the dynamics. -->
    <force name="world_on_cart" site="O"/>
    <force name="cart_on_pendulum" site="pivot"/>
  </sensor>
</mujoco>
