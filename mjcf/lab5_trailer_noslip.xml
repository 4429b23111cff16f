<!-- lab5_trailer_noslip (same model as lab5_trailer.xml; the no-slip system's file): 2-DOF car trailer with a lateral hitch spring (spec lab5_trailer.md, notes 4.5
     Lab 5). The car's frame: inertial (the car moves at constant U along +X), origin at the car's
     hitch point; the ground moves at (-U, 0, 0) in it, and the car needs no model. One body
     `trailer` whose frame origin is the trailer's hitch point, body +x forward (toward the hitch),
     y to the left, z up, on two joints in this order:
     - `hitch_y`: slide along world Y, qpos = the Y of the trailer's hitch; stiffness k with
       springref 0 is the lateral hitch spring (force -k y = +k delta_s, delta_s = -y);
     - `yaw`: hinge about Z through the hitch, qpos = th.
     No X joint: the kinematic tree supplies the longitudinal hitch force Fh. Inertial at (-a, 0, 0)
     with mass m and diaginertia (Ig, Ig, Ig) (only Izz enters the planar motion; equal entries
     satisfy the triangle inequality). Site `axle` at (-L, 0, 0) is the lumped rear tire. Gravity
     zero, contacts off. Nominal values are set `handout` with gain 1 (m = 818.18 kg, a = 0.980303,
     b = 1.153297, L = 2.1336 m, Ig = m a b = 925.03 kg m^2, k = m (2 pi 2)^2 = 129202 N/m); the
     harness writes each run's set into the compiled model.
     Not in this file: the rear tire's lateral force, from the axle's velocity over the moving
     ground (slip: Ct alpha_t; no-slip: the penalty damper N Ct/U on the lateral velocity). MJCF
     cannot express it; the harness applies it through mjcb_passive at every RK4 stage (modules
     lab5_trailer.rs, lab5_trailer_noslip.rs). In MuJoCo's own viewer the trailer therefore
     swings on its spring without a tire. -->
<mujoco model="lab5_trailer_noslip">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 0">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="trailer" pos="0 0 0">
      <joint name="hitch_y" type="slide" axis="0 1 0" pos="0 0 0" stiffness="129202.09" springref="0" damping="0" armature="0" frictionloss="0"/>
      <joint name="yaw" type="hinge" axis="0 0 1" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <inertial pos="-0.980303 0 0" mass="818.1818" diaginertia="925.03 925.03 925.03"/>
      <!-- Drawn only (no contact, no mass: the inertial above is the trailer's). -->
      <geom type="capsule" fromto="-2.1336 0 0.3 0 0 0.3" size="0.1" mass="0" contype="0" conaffinity="0" rgba="0.6 0.6 0.65 1"/>
      <site name="hitch" pos="0 0 0" size="0.05" rgba="0.9 0.2 0.2 1"/>
      <site name="axle" pos="-2.1336 0 0" size="0.05" rgba="0.2 0.2 0.9 1"/>
    </body>
  </worldbody>
</mujoco>
