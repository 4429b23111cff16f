<!-- lab4_half_car: half car (bicycle model) in the horizontal plane (spec lab4_half_car.md, notes
     4.4 Lab 4). One body `car` whose frame origin is the c.g., on slides X, Y along world x, y and a
     hinge th about world z, in this order: qpos = (X, Y, th), qvel = (X', Y', r). Body +x is forward
     (toward the front axle), y to the left, z up. Inertial: mass m at the c.g. with diaginertia
     (Iz, Iz, Iz), Iz = m a b / 2 (only Izz enters the planar motion; equal entries satisfy the
     triangle inequality). Gravity is zero (it has no component along the three joints). Nominal
     values are parameter set `nominal_si` (m = 1520 kg, a = 1.2 m, b = 1.5 m, Iz = 1368 kg m^2);
     the harness writes each run's set (including `notes_gui`, in the code's ft/lb units) into the
     compiled model.
     Sites `front` at (a, 0, 0) and `rear` at (-b, 0, 0) are the lumped axles.
     Not in this file: the tire forces (linear in the slip angles, from each axle's velocity over
     the ground, the front one along the steered wheel's left normal) and the longitudinal force
     that holds the forward speed u at U. MJCF cannot express either; the harness applies both
     through mjcb_passive at every RK4 stage (module lab4_half_car.rs). In MuJoCo's own viewer the
     car therefore coasts freely. -->
<mujoco model="lab4_half_car">
  <compiler angle="radian"/>
  <option timestep="5e-4" integrator="RK4" gravity="0 0 0">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="car" pos="0 0 0">
      <joint name="X" type="slide" axis="1 0 0" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <joint name="Y" type="slide" axis="0 1 0" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <joint name="th" type="hinge" axis="0 0 1" pos="0 0 0" damping="0" armature="0" frictionloss="0"/>
      <inertial pos="0 0 0" mass="1520" diaginertia="1368 1368 1368"/>
      <!-- Drawn only (no contact, no mass: the inertial above is the car's). -->
      <geom type="box" size="1.6 0.8 0.3" mass="0" contype="0" conaffinity="0" rgba="0.6 0.6 0.65 1"/>
      <site name="cg" pos="0 0 0" size="0.05" rgba="0.9 0.2 0.2 1"/>
      <site name="front" pos="1.2 0 0" size="0.05" rgba="0.2 0.9 0.2 1"/>
      <site name="rear" pos="-1.5 0 0" size="0.05" rgba="0.2 0.2 0.9 1"/>
    </body>
  </worldbody>
</mujoco>
