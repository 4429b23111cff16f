<!-- fin_p4_disk_rolling_around_post: a uniform disk (M = 3.4 kg, R = 0.42 m, thickness h = 0.12 m)
     on a massless horizontal axle of length L = 0.85 m from point 0 on a vertical post; the axle
     turns about the post (psi), the disk spins on the axle (phi), and the disk rolls without slip
     on level ground R below 0 (spec fin_p4_disk_rolling_around_post.md, "MuJoCo model notes").
     0 is the world origin, the ground is z = -R (no ground geom: rolling is a joint equality).
     M, R and h live here (the disk's inertia is MuJoCo's own, from the cylinder geom); the
     harness checks that the parameter set matches them, and writes L and g. -->
<mujoco model="fin_p4_disk_rolling_around_post">
  <compiler angle="radian" inertiafromgeom="auto"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <!-- The axle: origin at 0, turning about the post axis (world +z) by psi. Massless in the
         notes; MuJoCo needs a positive mass and inertia on a moving body. -->
    <body name="axle" pos="0 0 0">
      <joint name="psi" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
      <!-- Point 0, on the axle, axes those of the rotating frame xyz (x = y cross z, y along
           the axle, z up): the torque sensor reads the moment between the world and the
           axle-disk assembly about 0 in xyz. -->
      <site name="post0" pos="0 0 0" size="0.02"/>
      <!-- The optional pitch hinge about the axle frame's x at 0 (spec (e), (f)), on a massless
           intermediate body. It is locked at 0 by the equality `pitch_lock` below, so the
           motion is the notes' (the pivot holds the axle horizontal); its qfrc_bias entry is
           the generalized force about x that keeps the pitch acceleration zero, and its
           mj_fullM entry the moment of inertia about x through 0. -->
      <body name="pitch_frame" pos="0 0 0">
        <joint name="pitch" type="hinge" axis="1 0 0" pos="0 0 0"/>
        <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
        <!-- The disk: its c.g. at (0, L, 0) on the axle; phi is its spin about the axle's +y. -->
        <body name="disk" pos="0 0.85 0">
          <joint name="phi" type="hinge" axis="0 1 0" pos="0 0 0"/>
          <!-- Uniform solid cylinder, radius R, half-length h/2, axis along y; MuJoCo computes
               the body inertia from it (no <inertial>). No collisions, no ground. -->
          <geom name="disk" type="cylinder" size="0.42 0.06" zaxis="0 1 0" mass="3.4" contype="0" conaffinity="0" rgba="0.3 0.3 0.8 0.7"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- Rolling without slip: phi = a0 + c1 psi. c1 is taken from the engine (mj_jac of the
         contact point (0, L, -R) in the axle frame at the initial configuration: the ratio
         phi'/psi' that makes its velocity zero) and a0 = phi(0) - c1 psi(0); the harness writes
         both for each run's parameter set (-L/R = -2.0238 here, a0 = 0). Stiffened: solimp at
         MuJoCo's largest impedance d = 0.9999 (dmin = dmax), time constant 0.002 s = 2 x the
         timestep (refsafe's least), critically damped. -->
    <joint name="rolling" joint1="phi" joint2="psi" polycoef="0 -2.0238095238095237 0 0 0" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
    <!-- The pivot holds the axle horizontal: pitch = 0, as stiff. -->
    <joint name="pitch_lock" joint1="pitch" polycoef="0 0 0 0 0" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
  <actuator>
    <!-- tau_z(t) about the post axis on the axle (run_c only); set at every RK4 stage. -->
    <motor name="tau_z" joint="psi" gear="1" ctrllimited="false"/>
  </actuator>
  <sensor>
    <torque name="post_torque" site="post0"/>
    <subtreeangmom name="disk_angmom" body="disk"/>
    <subtreecom name="disk_com" body="disk"/>
    <subtreelinvel name="disk_linvel" body="disk"/>
  </sensor>
</mujoco>
