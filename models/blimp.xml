<!--
  blimpsim: the 5 m x 2 m research blimp of the H-infinity/PPO paper, for MuJoCo 2.2.2.

  Frames: world x forward/east, z up. The "hull" body frame sits at the
  envelope centre, which is also the centre of buoyancy; body x points to the
  nose, z up. All angles in this file are radians (compiler angle="radian").

  What MuJoCo does here: rigid-body dynamics of 7 bodies (hull with a free
  joint, 4 flaps and the thrust-vector stick on hinges), gravity, and the
  position servos of the flaps and the stick. Everything aerodynamic --
  buoyancy, added mass with its acceleration term, Munk terms, hull/fin/flap
  lift and drag, thrust, wind -- is applied by the Rust plugin
  (src/physics/) from the coefficients in <custom> below; the plugin reads
  the geometry of force points from the named sites.

  MuJoCo's own fluid models are off on purpose: option density is 0 (a
  positive density would switch on the inertia-box drag on every body, and
  fluidshape="ellipsoid" would add MuJoCo's velocity-dependent added-mass
  terms on top of the plugin's). The air density lives in the numeric
  "air_density" instead. No contacts in flight: every geom has
  contype = conaffinity = 0 and the contact flag is disabled.

  Plant parameters are physical (geometry, literature coefficients) except
  the few marked IDENTIFIED, which were fitted against the authors' logged
  Gazebo coil flights (data/gazebo-logs/, `blimpsim identify`) within the
  stated physical range.

  Masses (kg) follow the vehicle data (facts 1): envelope fabric 2.90,
  helium 1.72, gondola 1.105, stick 0.705, two prop pods 0.5, nose ballast
  0.4, fins 3 x 0.58 + 0.41, flaps 4 x 0.113, tail motor 0.127. These sum
  to 10.559 kg; the stated vehicle total is 11.3 kg, so the unitemised
  0.741 kg (electronics, cabling) sits in the gondola. The gondola position
  (0.979, 0, -0.992), with the stick under it, is chosen so that the centre of gravity is 0.34 m
  straight below the centre of buoyancy (no pitch trim offset).
-->
<mujoco model="blimp">
  <compiler angle="radian" autolimits="true"/>
  <!-- timestep: chosen by the dt vs dt/2 convergence test (README, physics
       section); Blimp::new can override it through BlimpConfig. -->
  <option timestep="0.01" gravity="0 0 -9.80665" density="0" viscosity="0" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.35 0.45 0.35" rgb2="0.30 0.40 0.30" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="50 50"/>
    <material name="envelope" rgba="0.85 0.85 0.9 0.9"/>
    <material name="fin" rgba="0.2 0.3 0.8 1"/>
    <material name="flap" rgba="0.9 0.5 0.1 1"/>
    <material name="gear" rgba="0.25 0.25 0.25 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
    <site size="0.03" rgba="1 0 0 0.5" group="4"/>
    <!-- Position servos as PD: force = kp (ctrl - q) - kv qdot. A general
         actuator keeps the damping explicit (joint damping would be made
         implicit by MuJoCo's Euler integrator and break the exact
         added-mass solve). -->
    <default class="flap">
      <joint type="hinge" range="-0.8727 0.8727" armature="0.02"/>
      <general gaintype="fixed" gainprm="40" biastype="affine" biasprm="0 -40 -2.2" ctrlrange="-0.7854 0.7854"/>
      <geom type="box" size="0.25 0.005 0.16" pos="-0.25 0 0" mass="0.113" material="flap"/>
    </default>
  </default>

  <custom>
    <!-- ===== All tunable physics coefficients of the blimp (SI units) =====
         Piecewise-linear tables are flat lists of (angle_deg, value) pairs in
         increasing angle over [0, 90] deg; they are mirrored for negative
         angles and for reversed flow (angle > 90 deg). -->

    <!-- This plant and the form of each plugin term (src/physics/terms.rs;
         models/blimp-gazebo.xml selects the authors' Gazebo forms). -->
    <text name="plant" data="physical"/>
    <text name="plant_terms" data="buoyancy=lift aero=physical added_mass=spheroid motors=inflow_lapse servos=dynamic wind=dryden"/>

    <!-- Air density, kg/m^3 (facts 1). -->
    <numeric name="air_density" data="1.2041"/>
    <!-- Buoyancy: net lift of the gas at level b = 1, N, acting at the
         centre of buoyancy (site cb). A lift, not a fraction of the model's
         weight: a payload body added to the model makes the blimp heavier.
         110.815 N = 11.3 kg x 9.80665 m/s^2, the vehicle's stated total mass: the
         original is nominally neutral (net lift ~ weight within ~1 %). Note
         rho V g = 123.7 N for the 10.47 m^3 envelope: the gas's net lift is
         what the helium leaves of it, and the original counted the helium
         both in the lift and in the mass; only the net value matters here. -->
    <numeric name="buoyancy_lift_n" data="110.815145"/>

    <!-- Hull zero-lift drag coefficient on the frontal area pi b^2, along
         the axis at the centre. Literature: Hoerner's streamlined-body law
         CD = Cf (3 L/D + 4.5 (D/L)^0.5 + 21 (D/L)^2) with the turbulent
         Cf = 0.074 Re^-0.2 at Re_L = 9.6e5 (2.9 m/s, 5 m) gives 0.064 for
         L/D = 2.5; laminar/transitional flow gives 0.04-0.05 (range
         0.04-0.07). Not identified. -->
    <numeric name="hull_cd0" data="0.064"/>
    <!-- Hull cross-flow, after Jones & DeLaurier (1983): ahead of the
         separation point the flow stays attached and the potential-flow
         (Munk) pressure of the added mass acts; aft of it the boundary layer
         is separated, the potential pressure is not recovered (the plugin
         takes that part of the added mass's Munk couple back, as the
         slender-body lift (k2 - k1) rho U v_n dA/dx per length) and the hull
         feels viscous cross-flow drag instead: each station feels
         -1/2 rho (eta c_dc) 2 r(x) dx v_n |v_n| from its own cross-flow
         velocity v_n (including omega x r), growing as sin^2(alpha), with no
         linear lift. eta c_dc: a circular cylinder's subcritical cross-flow
         drag (~1.2) times the finite-length factor of a fineness-2.5 body
         (eta ~ 0.55, Jorgensen): 0.66, range 0.5-0.8, not identified.
         hull_separation_x_m: body x of the separation point, IDENTIFIED
         against the logged flights (course rate at saturated rudder, descent
         and climb rates, T) within the plausible range -2.0..0.0 m (from the
         maximum-thickness station, where the pressure gradient turns
         adverse, to 0.9 L from the nose): -1.5 m, 0.8 L from the nose.
         Without a separated aft body (the full Munk couple and uniform
         viscous cross-flow) this hull flat-spins at any rudder input. -->
    <numeric name="hull_crossflow_cd" data="0.66"/>
    <numeric name="hull_crossflow_stations" data="20"/>
    <numeric name="hull_separation_x_m" data="-1.5"/>

    <!-- Appendage drag: every site named drag_<item> carries a bluff-body
         drag area <site name>_cda_m2 (m^2), applied at the site against the
         local air velocity, F = -1/2 rho CdA |v| v. Values from the parts'
         geometry and Hoerner's coefficients, not identified:
         gondola box 0.2 x 0.16 m frontal, Cd 1.05: 0.034;
         stick (0.75 m x 0.03 m, Cd 1.2) + two pods (0.12 x 0.15 m, Cd 0.9): 0.059;
         tail motor 0.08 x 0.08 m, Cd 1.0: 0.0064. -->
    <numeric name="drag_gondola_cda_m2" data="0.034"/>
    <numeric name="drag_stick_cda_m2" data="0.059"/>
    <numeric name="drag_tail_motor_cda_m2" data="0.0064"/>

    <!-- Fixed fins and movable flaps: area per surface, m^2, and tables. -->
    <numeric name="fin_area" data="0.16"/>
    <numeric name="fin_cl" data="0 0  22 0.6  90 0"/>
    <numeric name="fin_cd" data="0 0.075  22 0.6375  90 1.2"/>
    <numeric name="flap_area" data="0.16"/>
    <numeric name="flap_cl" data="0 0  22 2.0  90 0"/>
    <numeric name="flap_cd" data="0 0  22 0.6  90 1.2"/>

    <!-- Servos: flap deflection at |command| = 1 (rad): 22 deg, the flaps'
         stall angle in the tables above (the original commanded 45 deg,
         beyond which a stalled flap loses side force while it gains drag:
         more command would mean less control); stick tilt at |command| = 1
         (rad, 90 deg; joint range +-100 deg); slew-rate limits of the servo
         setpoints, rad/s (the original's 2 rad/s). Servo map linear:
         sigma = stick_max epsilon. -->
    <numeric name="flap_max_rad" data="0.38397"/>
    <numeric name="flap_rate_rad_s" data="2.0"/>
    <numeric name="stick_max_rad" data="1.5708"/>
    <numeric name="stick_rate_rad_s" data="2.0"/>

    <!-- Thrusters: static thrust per main motor at full speed, N (the
         original's 9.3 N); tail rotor, N (IDENTIFIED against the logged
         course rate at saturated rudder; original 0.84 N); main propellers'
         zero-thrust inflow at full speed, m/s (linear C_T(J); IDENTIFIED
         against the logged mean ground speed and T; plausible range
         5-20 m/s: 1.0-1.3 times the pitch speed of 4.5-7 inch-pitch hobby
         propellers at 5,000-8,000 rpm); reverse over forward thrust
         (IDENTIFIED against the logged descent rates; plausible range
         0.5-0.9 for fixed-pitch propellers run backwards; the paper:
         reverse thrust is less efficient); first-order motor-speed lag, s
         (the original's time constants up/down, not identified). Tail rotor
         identified range 0.5-2.5 N (a 0.13 kg motor with a 5-7 inch
         propeller). -->
    <numeric name="main_thrust_max_n" data="9.3"/>
    <numeric name="tail_thrust_max_n" data="2.0"/>
    <numeric name="prop_zero_thrust_inflow_mps" data="15.0"/>
    <numeric name="prop_reverse_ratio" data="0.9"/>
    <numeric name="motor_tau_s" data="1.0"/>

    <!-- Dryden turbulence (MIL-F-8785C low altitude): the airspeed that
         converts the spatial spectra to time is the vehicle's own (frozen
         turbulence), never taken below this floor, m/s (a hovering blimp
         would otherwise freeze the gusts); the altitude band the
         low-altitude form is valid in, m. Scale lengths and intensities
         follow the current altitude. -->
    <numeric name="dryden_min_airspeed_mps" data="1.0"/>
    <numeric name="dryden_altitude_range_m" data="3.048 304.8"/>
    <!-- Gusts are sampled on this fixed clock, s, and interpolated linearly
         in between, so the wind is the same function of time whatever the
         physics step (dt and dt/2 runs see the same gusts). -->
    <numeric name="dryden_sample_s" data="0.05"/>
  </custom>

  <worldbody>
    <light name="sun" pos="0 0 300" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="500 500 1" material="grid"/>

    <body name="hull" pos="0 0 100">
      <freejoint name="root"/>
      <!-- Helium: a solid ellipsoid is right for the gas. -->
      <geom name="envelope" type="ellipsoid" size="2.5 1 1" mass="1.72" material="envelope"/>
      <!-- Envelope fabric: a thin shell. MuJoCo 2.2.2 has no shell inertia,
           so the mass sits in an invisible solid ellipsoid whose semi-axes
           (2.930, 1.347, 1.347) give the shell's inertia (Ixx 2.10,
           Iyy = Izz 6.03 kg m^2 for 2.90 kg on the 2.5 x 1 x 1 surface). -->
      <geom name="envelope_fabric" type="ellipsoid" size="2.9301 1.3465 1.3465" mass="2.90" group="5" rgba="0 0 0 0"/>
      <geom name="gondola" type="box" pos="0.979 0 -0.992" size="0.25 0.1 0.08" mass="1.846" material="gear"/>
      <geom name="nose_ballast" type="sphere" pos="2.45 0 0" size="0.04" mass="0.4" material="gear"/>
      <geom name="fin_top" type="box" pos="-1.5 0 0.83" size="0.25 0.01 0.16" mass="0.58" material="fin"/>
      <geom name="fin_bottom" type="box" pos="-1.5 0 -0.83" size="0.25 0.01 0.16" mass="0.41" material="fin"/>
      <geom name="fin_left" type="box" pos="-1.5 0.83 0" size="0.25 0.16 0.01" mass="0.58" material="fin"/>
      <geom name="fin_right" type="box" pos="-1.5 -0.83 0" size="0.25 0.16 0.01" mass="0.58" material="fin"/>
      <geom name="tail_motor" type="cylinder" pos="-2.57 0 -0.83" zaxis="0 1 0" size="0.04 0.04" mass="0.127" material="gear"/>

      <site name="cb" pos="0 0 0"/>
      <site name="drag_gondola" pos="0.979 0 -0.992"/>
      <site name="drag_tail_motor" pos="-2.57 0 -0.83"/>
      <!-- Aerodynamic surfaces: site x = chord (to the front), site z = the
           surface normal. -->
      <site name="fin_top" pos="-1.5 0 0.83" zaxis="0 1 0"/>
      <site name="fin_bottom" pos="-1.5 0 -0.83" zaxis="0 1 0"/>
      <site name="fin_left" pos="-1.5 0.83 0"/>
      <site name="fin_right" pos="-1.5 -0.83 0"/>
      <!-- Thrusters push along their site's +z. The tail rotor pushes to
           -y (starboard) for positive rudder, which yaws the nose to port. -->
      <site name="tail_rotor" pos="-2.57 0 -0.83" zaxis="0 -1 0"/>

      <!-- Rudder flaps hinge about body z: positive angle swings the trailing
           edge to starboard (-y), which yaws the nose to starboard; the
           rudder command maps with a minus sign (positive zeta: nose to port). -->
      <body name="flap_top" pos="-1.75 0 0.83">
        <joint name="rudder_top" class="flap" axis="0 0 1"/>
        <geom name="flap_top" class="flap" size="0.25 0.005 0.16"/>
        <site name="flap_top" pos="-0.25 0 0" zaxis="0 1 0"/>
      </body>
      <body name="flap_bottom" pos="-1.75 0 -0.83">
        <joint name="rudder_bottom" class="flap" axis="0 0 1"/>
        <geom name="flap_bottom" class="flap" size="0.25 0.005 0.16"/>
        <site name="flap_bottom" pos="-0.25 0 0" zaxis="0 1 0"/>
      </body>
      <!-- Elevator flaps hinge about body y: positive angle lifts the
           trailing edge, which pitches the nose up. -->
      <body name="flap_left" pos="-1.75 0.83 0">
        <joint name="elevator_left" class="flap" axis="0 1 0"/>
        <geom name="flap_left" class="flap" size="0.25 0.16 0.005"/>
        <site name="flap_left" pos="-0.25 0 0"/>
      </body>
      <body name="flap_right" pos="-1.75 -0.83 0">
        <joint name="elevator_right" class="flap" axis="0 1 0"/>
        <geom name="flap_right" class="flap" size="0.25 0.16 0.005"/>
        <site name="flap_right" pos="-0.25 0 0"/>
      </body>

      <!-- Thrust-vector stick just under the gondola, hinged about body -y
           so that a positive angle tilts the thrust backward (paper: epsilon
           > 0 tilts backward). At angle 0 the props thrust straight up; at
           -90 deg straight forward. Its mass sits on the hinge axis. -->
      <body name="stick" pos="0.979 0 -1.2">
        <joint name="stick" type="hinge" axis="0 -1 0" range="-1.7453 1.7453" armature="0.05"/>
        <geom name="stick" type="capsule" fromto="0 -0.375 0 0 0.375 0" size="0.015" mass="0.705" material="gear"/>
        <geom name="pod_left" type="cylinder" pos="0 0.375 0" size="0.06 0.075" mass="0.5" material="gear"/>
        <geom name="pod_right" type="cylinder" pos="0 -0.375 0" size="0.06 0.075" mass="0.5" material="gear"/>
        <site name="prop_left" pos="0 0.375 0"/>
        <site name="prop_right" pos="0 -0.375 0"/>
        <site name="drag_stick" pos="0 0 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="rudder_top" class="flap" joint="rudder_top"/>
    <general name="rudder_bottom" class="flap" joint="rudder_bottom"/>
    <general name="elevator_left" class="flap" joint="elevator_left"/>
    <general name="elevator_right" class="flap" joint="elevator_right"/>
    <general name="stick" joint="stick" gaintype="fixed" gainprm="40" biastype="affine" biasprm="0 -40 -3.0" ctrlrange="-1.5708 1.5708"/>
  </actuator>
</mujoco>
