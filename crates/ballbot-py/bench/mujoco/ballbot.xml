<!--
  The default ballbot (ballbot.Ballbot(): the thesis's four-omniwheel robot,
  docs/model.md) as a MuJoCo model, for timing MuJoCo against the ballbot
  crate on the same problem (bench/mujoco_compare.py). SI units throughout.

  Why it is comparable:
  - The same five degrees of freedom in the same order and convention as
    the ballbot's state: slides x, y (m) of the ball centre C, then hinges
    psi_x, psi_y, psi_z (rad) of the body about its own axes in that order.
    MuJoCo composes the joints of one body as R = Rx(psi_x) Ry(psi_y) Rz(psi_z),
    the model's body orientation, about the body origin C.
  - The same masses and inertias: the ball (1.5 kg, its rolling inertia
    I_b / r_b^2 = k_b m_b = 1 kg as the armature of each slide, exactly the
    ball's kinetic energy for w_b = (-y_dot, x_dot, 0) / r_b); the body
    (10 kg at l = 0.75 m above C, central inertia diag(I_rx, I_ry, I_rz));
    four 0.06 kg omniwheels at their centres c_i = (r_b + r_w) n_i with
    transverse inertia J_wt about the axle's normals.
  - The same four motors as actuators, through the omniwheel transmission
    linearised at upright: fixed tendon drive_i is the wheel's speed
    relative to the body, theta_i_dot = (r_b / r_w) a_i . (w_r - w_b), so
    the motor on it gives the generalised force J^T tau. Fixed tendon
    spin_i is the wheel's absolute spin a_i . w_r + theta_i_dot; its
    armature J_ws is the wheel's spin inertia (rotor included). At upright
    the mass matrix, gravity and input matrix are those of the ballbot
    model: bench/mujoco_compare.py checks that the accelerations agree
    before it times anything.
  - RK4 at 1 ms, as the ballbot benchmarks step.
  - Nothing MuJoCo would compute that the ballbot does not: no geoms (so no
    collision detection), contacts and constraints disabled. This is the
    cheapest MuJoCo model of this robot, so the ratios favour MuJoCo.

  What it does not model: the rolling contacts. The ball slides on ideal
  rails instead of rolling on the floor, and the omniwheels' no-slip
  constraint on the ball is replaced by its upright linearisation (constant
  tendon coefficients). Away from upright the ballbot's mass matrix and
  input matrix depend on the tilt; here they do not, so trajectories part
  as the robot tilts (by 1 % of the state after falling for 0.5 s from a
  0.01 rad tilt to 0.17 rad).

  Numbers, for wheel i at azimuth beta_i (90, 0, 270, 180 deg) and contact
  zenith theta_c = 0.6784461321644878 rad, r_b = 0.25, r_w = 0.035 m:
  axle a_i = (cos theta_c cos beta_i, cos theta_c sin beta_i, -sin theta_c),
  n_i = (sin theta_c cos beta_i, sin theta_c sin beta_i, cos theta_c);
  drive_i coefficients (x, y, psi_x, psi_y, psi_z) =
  (-a_y / r_w, a_x / r_w, (r_b / r_w) a); spin_i = (-a_y / r_w, a_x / r_w,
  (r_b / r_w + 1) a); wheel inertia J_wt (1 - a a^T) + 1e-12 a a^T (MuJoCo
  needs a positive inertia; the spin is the tendon's armature).
-->
<mujoco model="ballbot">
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <body name="ball" pos="0 0 0.25">
      <joint name="x" type="slide" axis="1 0 0" armature="1"/>
      <joint name="y" type="slide" axis="0 1 0" armature="1"/>
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.0625 0.0625 0.0625"/>
      <body name="body">
        <joint name="psi_x" type="hinge" axis="1 0 0"/>
        <joint name="psi_y" type="hinge" axis="0 1 0"/>
        <joint name="psi_z" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0.75" mass="10" diaginertia="0.26458333333333334 0.26458333333333334 0.11249999999999999"/>
        <body name="wheel1" pos="0 0.17886144574428117 0.22188641965263572">
          <inertial pos="0 0 0" mass="0.06" fullinertia="2.2875e-05 9.00958704749472e-06 1.3865413952505283e-05 0 0 1.1176834573332654e-05"/>
        </body>
        <body name="wheel2" pos="0.17886144574428117 0 0.22188641965263572">
          <inertial pos="0 0 0" mass="0.06" fullinertia="9.00958704749472e-06 2.2875e-05 1.3865413952505283e-05 0 1.1176834573332654e-05 0"/>
        </body>
        <body name="wheel3" pos="0 -0.17886144574428117 0.22188641965263572">
          <inertial pos="0 0 0" mass="0.06" fullinertia="2.2875e-05 9.00958704749472e-06 1.3865413952505283e-05 0 0 -1.1176834573332654e-05"/>
        </body>
        <body name="wheel4" pos="-0.17886144574428117 0 0.22188641965263572">
          <inertial pos="0 0 0" mass="0.06" fullinertia="9.00958704749472e-06 2.2875e-05 1.3865413952505283e-05 0 -1.1176834573332654e-05 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="drive1">
      <joint joint="x" coef="-22.244252596755455"/>
      <joint joint="psi_y" coef="5.5610631491888647"/>
      <joint joint="psi_z" coef="-4.4827430011098031"/>
    </fixed>
    <fixed name="drive2">
      <joint joint="y" coef="22.244252596755455"/>
      <joint joint="psi_x" coef="5.5610631491888647"/>
      <joint joint="psi_z" coef="-4.4827430011098031"/>
    </fixed>
    <fixed name="drive3">
      <joint joint="x" coef="22.244252596755455"/>
      <joint joint="psi_y" coef="-5.5610631491888647"/>
      <joint joint="psi_z" coef="-4.4827430011098031"/>
    </fixed>
    <fixed name="drive4">
      <joint joint="y" coef="-22.244252596755455"/>
      <joint joint="psi_x" coef="-5.5610631491888647"/>
      <joint joint="psi_z" coef="-4.4827430011098031"/>
    </fixed>
    <fixed name="spin1" armature="0.00021025200000000002">
      <joint joint="x" coef="-22.244252596755455"/>
      <joint joint="psi_y" coef="6.339611990075305"/>
      <joint joint="psi_z" coef="-5.1103270212651761"/>
    </fixed>
    <fixed name="spin2" armature="0.00021025200000000002">
      <joint joint="y" coef="22.244252596755455"/>
      <joint joint="psi_x" coef="6.339611990075305"/>
      <joint joint="psi_z" coef="-5.1103270212651761"/>
    </fixed>
    <fixed name="spin3" armature="0.00021025200000000002">
      <joint joint="x" coef="22.244252596755455"/>
      <joint joint="psi_y" coef="-6.339611990075305"/>
      <joint joint="psi_z" coef="-5.1103270212651761"/>
    </fixed>
    <fixed name="spin4" armature="0.00021025200000000002">
      <joint joint="y" coef="-22.244252596755455"/>
      <joint joint="psi_x" coef="-6.339611990075305"/>
      <joint joint="psi_z" coef="-5.1103270212651761"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="tau1" tendon="drive1"/>
    <motor name="tau2" tendon="drive2"/>
    <motor name="tau3" tendon="drive3"/>
    <motor name="tau4" tendon="drive4"/>
  </actuator>
</mujoco>
