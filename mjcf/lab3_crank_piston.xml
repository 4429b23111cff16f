<!-- lab3_crank_piston: in-line slider-crank with a Karnopp-Margolis spring/damper between the rod
     end and the piston (spec lab3_crank_piston.md, notes 10473-12589). Plane x-y, z normal to it;
     the cylinder axis is +x through O. MuJoCo has no massless bodies and no equality that imposes
     x_e = f(th) exactly, so the linkage is built from parts: flywheel (hinge th about -z), rod
     (hinge phi about -z at the crank pin, tiny mass), slider (the rod end, slide xe, tiny mass)
     joined to the rod by a stiff `connect`, and the piston (slide x, mass m). The spring and damper
     are a fixed tendon of length x - xe with springlength 0.
     Written in the reference configuration th = phi = 0 (pin at (0, R), rod end on the axis at
     s = sqrt(L^2 - R^2)); both slides have ref = s, so their qpos are absolute positions from O.
     Nominal values are the `code` set (L = 3 R, M = 2.0/2.2 kg) with f_n = 150 Hz, zeta = 0.35; the
     harness writes each run's set (masses, inertias, geometry, k, b) into the compiled model. -->
<mujoco model="lab3_crank_piston">
  <compiler angle="radian"/>
  <!-- The connect's time constant is 2 x timestep (MuJoCo's refsafe floor at 1e-5 s). -->
  <option timestep="1e-5" integrator="RK4" gravity="0 0 0">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="flywheel" pos="0 0 0">
      <joint name="th" type="hinge" axis="0 0 -1" pos="0 0 0"/>
      <!-- Uniform disk: Izz = M R^2 / 2; Ixx = Iyy = Izz / 2 do not enter the planar dynamics. -->
      <inertial pos="0 0 0" mass="0.909090909" diaginertia="0.000683011 0.000683011 0.001366022"/>
      <geom type="cylinder" size="0.0548201456 0.004" contype="0" conaffinity="0" rgba="0.6 0.6 0.7 0.6" mass="0"/>
      <body name="rod" pos="0 0.0548201456 0">
        <joint name="phi" type="hinge" axis="0 0 -1" pos="0 0 0"/>
        <!-- The notes' rod is massless: EPS = 1e-5 kg at mid-rod (9e-5 of m), inertia EPS L^2 / 12. -->
        <inertial pos="0.0775273934 -0.0274100728 0" mass="1e-5" diaginertia="2.254e-8 2.254e-8 2.254e-8"/>
        <geom type="capsule" fromto="0 0 0 0.1550547868 -0.0548201456 0" size="0.003" contype="0" conaffinity="0" mass="0"/>
      </body>
    </body>
    <body name="slider" pos="0.1550547868 0 0">
      <!-- The rod end on the axis: x_e, absolute from O (ref = s). -->
      <joint name="xe" type="slide" axis="1 0 0" ref="0.1550547868"/>
      <inertial pos="0 0 0" mass="1e-5" diaginertia="1e-12 1e-12 1e-12"/>
      <geom type="sphere" size="0.004" contype="0" conaffinity="0" mass="0" rgba="0.2 0.2 0.2 1"/>
    </body>
    <body name="piston" pos="0.1550547868 0 0">
      <joint name="x" type="slide" axis="1 0 0" ref="0.1550547868"/>
      <inertial pos="0 0 0" mass="0.113636364" diaginertia="1e-6 1e-6 1e-6"/>
      <geom type="box" size="0.02 0.038 0.01" contype="0" conaffinity="0" mass="0" rgba="0.8 0.3 0.2 0.8"/>
    </body>
  </worldbody>
  <equality>
    <!-- Rod end (rod frame, reference configuration) to slider origin. solref: time constant
         2 x 1e-5 s, critically damped; solimp near 1. -->
    <connect name="rod_end" body1="rod" body2="slider" anchor="0.1550547868 -0.0548201456 0"
             solref="2e-5 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
  <tendon>
    <!-- Karnopp-Margolis link: length x - xe, k (x - xe) and b (x' - xe'); rest length 0. -->
    <fixed name="link" stiffness="100939.136" damping="74.9698247" springlength="0">
      <joint joint="x" coef="1"/>
      <joint joint="xe" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="tau" joint="th" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
