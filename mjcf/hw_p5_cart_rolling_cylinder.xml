<!-- hw_p5_cart_rolling_cylinder: a cart on a smooth floor carrying a cylinder that rolls without
     slip on its top, tied to a post on the cart by a spring k and a damper b at its axle
     (spec hw_p5_cart_rolling_cylinder.md, option B: the rolling is a soft equality constraint).
     The notes' x-y plane is MuJoCo's x-z plane. Values are the suite's set `solid`
     (M = 2.4, m = 0.9, R = 0.12, Ig = m R^2/2 = 0.00648, k = 35, b = 0.6, g = 9.81); the harness
     writes each run's set into the compiled model. -->
<mujoco model="hw_p5_cart_rolling_cylinder">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="cart" pos="0 0 0">
      <!-- No spring or damper to the ground; F(t) drives this joint. -->
      <joint name="x" type="slide" axis="1 0 0"/>
      <!-- The cart only translates: its rotational inertia is irrelevant but must be positive. -->
      <inertial pos="0 0 0" mass="2.4" diaginertia="1e-3 1e-3 1e-3"/>
      <geom type="box" size="0.3 0.1 0.03" pos="0 0 -0.03" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.8 1"/>
      <geom type="box" size="0.01 0.1 0.08" pos="-0.28 0 0.08" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.8 1"/>
      <!-- Frame at the axle, R above the cart's top surface, where the spring is relaxed. -->
      <body name="cylinder" pos="0 0 0.12">
        <!-- s: the axle's displacement relative to the cart (and the post). The spring and the
             damper between the post and the axle are this joint's own stiffness and damping:
             their deflection is s = R th. -->
        <joint name="s" type="slide" axis="1 0 0" stiffness="35" springref="0" damping="0.6"/>
        <!-- phi: the cylinder's rotation. A positive rotation about +y carries the bottom
             contact point toward -x relative to the axle, so rolling without slip is s = R phi,
             and phi is the notes' th (clockwise as drawn). -->
        <joint name="phi" type="hinge" axis="0 1 0" pos="0 0 0"/>
        <!-- Mass m at the axle; Ig about the axis (only the y entry enters planar motion;
             Ig Ig Ig satisfies the triangle inequality). -->
        <inertial pos="0 0 0" mass="0.9" diaginertia="0.00648 0.00648 0.00648"/>
        <geom type="cylinder" fromto="0 -0.05 0 0 0.05 0" size="0.12" contype="0" conaffinity="0" mass="0" rgba="0.8 0.2 0.2 1"/>
        <geom type="box" size="0.1 0.051 0.005" contype="0" conaffinity="0" mass="0" rgba="1 1 1 1"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- Rolling without slip, s = R phi (polycoef: s = 0 + R phi). MuJoCo equality constraints
         are soft. Stiffened: solimp at MuJoCo's largest impedance, d = 0.9999 at every violation
         (dmin = dmax); time constant 0.002 s = 2 x the timestep, critically damped. MuJoCo's
         refsafe raises any time constant below 2 x timestep to 2 x timestep, so at a coarser
         timestep the constraint is as stiff as that step allows (tc = 2h). -->
    <joint name="rolling" joint1="s" joint2="phi" polycoef="0 0.12 0 0 0" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
  <actuator>
    <!-- F(t) on the cart, positive in +x; set at every RK4 stage by the control callback. -->
    <motor name="F" joint="x" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
