<!-- lab2_slotted_disk: a horizontal disk pinned at its centre O, turning about the vertical axis,
     with a straight slot at perpendicular distance a from O; a particle on a spring slides in the
     slot without friction (spec lab2_slotted_disk.md, notes 10012-10050).
     Disk frame: e1 = +x (along the vector a, toward the slot), e3 = +z (the rotation axis, out of
     the notes' page), e2 = e3 x e1 = +y (along the slot). qpos = [th, y], qvel = [th', y'].
     Nominal values are the `nominal` parameter set (m = 0.35 kg, Ig = 0.48 kg m^2, a = 0.12 m,
     f_n = 1 Hz so k = m (2 pi f_n)^2 = 13.8174462 N/m); the harness writes each run's set into the
     compiled model. The disk edge (R_d) is an event of the harness, not a joint limit: a limit
     would add constraint forces the notes' model does not have. -->
<mujoco model="lab2_slotted_disk">
  <compiler angle="radian"/>
  <!-- Gravity is normal to the disk and does no work on these joints: set to 0. -->
  <option timestep="1e-4" integrator="RK4" gravity="0 0 0">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="disk" pos="0 0 0">
      <joint name="th" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <!-- Izz = Ig - 1e-9: the particle's own 1e-9 kg m^2 about its centre adds back to Ig. The
           other two components (a thin disk's Izz / 2, plus a margin for the triangle inequality)
           do not enter the dynamics: the hinge is the only rotation. -->
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.25 0.25 0.479999999"/>
      <geom type="cylinder" size="0.45 0.005" contype="0" conaffinity="0" rgba="0.6 0.6 0.7 0.5" mass="0"/>
      <!-- The slot line x = a. -->
      <geom type="box" pos="0.12 0 0.006" size="0.004 0.44 0.001" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
      <site name="spring_anchor" pos="0.12 0 0.01" size="0.005"/>
      <body name="particle" pos="0.12 0 0">
        <!-- The frictionless slot: y along e2, spring relaxed at y = 0 (the end of a). -->
        <joint name="y" type="slide" axis="0 1 0" stiffness="13.8174462" springref="0" damping="0"/>
        <inertial pos="0 0 0" mass="0.35" diaginertia="1e-9 1e-9 1e-9"/>
        <geom type="sphere" pos="0 0 0.01" size="0.015" contype="0" conaffinity="0" rgba="0.8 0.2 0.2 1" mass="0"/>
        <site name="particle" pos="0 0 0.01" size="0.005"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <!-- Drawn only: no stiffness, damping or limits (the spring is the slide joint's stiffness). -->
    <spatial name="spring_visual" width="0.003">
      <site site="spring_anchor"/>
      <site site="particle"/>
    </spatial>
  </tendon>
  <actuator>
    <!-- tau on the disk, positive along +th. Open loop: ctrl = tau(t); P control: ctrl =
         Kp (w_des - th'), both set by the control callback at every RK4 stage. -->
    <motor name="tau" joint="th" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
