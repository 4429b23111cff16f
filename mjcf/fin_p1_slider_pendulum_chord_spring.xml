<!-- fin_p1_slider_pendulum_chord_spring: a block M on a frictionless straight guide, pushed by F(t),
     carrying a point pendulum (massless rod L, bob m) and a zero-free-length spring k from the bob to
     an anchor A fixed on the block at the bob's th = 0 position (spec fin_p1_slider_pendulum_chord_spring.md).
     The motion is in a horizontal plane (a top view): the guide runs along world y, the hinge is about
     world z, and gravity acts along -z, perpendicular to every degree of freedom (it does no work and
     its potential m g z is 0 at every configuration).
     Values are the suite's nominal set (M = 2.6, m = 0.45, L = 0.65, k = 38). -->
<mujoco model="fin_p1_slider_pendulum_chord_spring">
  <compiler angle="radian"/>
  <option timestep="1e-3" integrator="RK4" gravity="0 0 -9.81">
    <flag energy="enable" contact="disable"/>
  </option>
  <worldbody>
    <body name="block" pos="0 0 0">
      <!-- The guide: x along world y, positive in the direction of F. -->
      <joint name="x" type="slide" axis="0 1 0"/>
      <!-- The block only translates: its rotational inertia is irrelevant but must be positive. -->
      <inertial pos="0 0 0" mass="2.6" diaginertia="1e-3 1e-3 1e-3"/>
      <geom type="box" size="0.08 0.15 0.04" contype="0" conaffinity="0" rgba="0.3 0.3 0.8 1"/>
      <!-- Anchor A: the bob's position at th = 0, at L from the pivot P perpendicular to the guide. -->
      <site name="A" pos="0.65 0 0" size="0.02"/>
      <body name="pendulum" pos="0 0 0">
        <!-- Pivot P at the block origin. Rotation about +z carries +x toward +y: th > 0 moves the
             bob toward +x of the guide. -->
        <joint name="th" type="hinge" axis="0 0 1" pos="0 0 0"/>
        <!-- Point mass at the rod tip; 1e-10 kg m^2 is 5.3e-10 of m L^2 = 0.190. The rod is massless. -->
        <inertial pos="0.65 0 0" mass="0.45" diaginertia="1e-10 1e-10 1e-10"/>
        <geom type="capsule" fromto="0 0 0 0.65 0 0" size="0.01" contype="0" conaffinity="0" mass="0"/>
        <geom type="sphere" pos="0.65 0 0" size="0.04" contype="0" conaffinity="0" mass="0" rgba="0.8 0.2 0.2 1"/>
        <site name="bob" pos="0.65 0 0" size="0.02"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <!-- The chord spring: force k * |bob - A| along the chord, zero free length. springlength must be
         stated: 2.2.2's default is the tendon's length at qpos_spring (here 0 only by accident of qpos0). -->
    <spatial name="chord" stiffness="38" springlength="0" width="0.005">
      <site site="A"/>
      <site site="bob"/>
    </spatial>
  </tendon>
  <actuator>
    <!-- F(t) on the block along the guide; set at every RK4 stage by the control callback. -->
    <motor name="F" joint="x" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
