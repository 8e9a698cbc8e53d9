<!--
  blimpsim plant "gazebo": the authors' Gazebo vehicle as it actually ran in
  the paper's coil tests, for MuJoCo 2.2.2. Every number below is read from
  ../shared/reference/gazebo-vehicle.md (the authors' URDF, plugins and test
  scripts at robot-perception-group/robust_deep_residual_blimp @ 48f0b0c);
  section numbers (gv N) point into it. Nothing here is identified or tuned:
  where that file is silent, docs/physics.md says what we chose.

  The same plugin code runs this file and models/blimp.xml; the text
  "plant_terms" below selects the Gazebo forms of the terms:
  - buoyancy: the dynamicvolume plugin, (rho(T) V(T) - m_He) g with its own
    g = 9.80665 and the helium counted twice (gv 4);
  - aerodynamics: ten finliftdrag instances with the plugin's formulas and
    bugs (sweep, cos^2, the asymmetric cd below zero, density thinning;
    gv 5): two radial hull points, four fixed fins, four flaps; no
    separate hull drag, appendage drag, added mass or Munk moment (gv 6);
  - motors: rotors' motor model, thrust k w|w| of the 1-s lagged speed
    w = 50 delta (reversible at full strength, no inflow lapse; gv 3.2);
  - servos: ros_control's position interface, a 2 rad/s slew and a
    kinematic set of the joint (no servo dynamics, no reaction; gv 2.3);
  - wind: uniform (mean + Dryden at the normwind plugin's fixed intensity,
    W20 = 1 m/s, on even in calm air), no gust inertia (gv 7);
  - engine: g = 9.8 and 150 Hz (gv 8).

  Frames as in models/blimp.xml: the "hull" body frame sits at the envelope
  centre (the Gazebo hull link origin, base (-1.00, 0, 1.15)); body x to
  the nose, y to port, z up. Gazebo base-frame positions p map to p - (-1.00,
  0, 1.15) here.

  Mass: the rigid composite of gv 2.1, 11.28 kg with its centre of gravity
  0.032 m ahead of and 0.320 m below the hull centre, and the *effective*
  inertia about it (Ixx 10.11, Iyy 27.20, Izz 24.54, xz +3.44 kg m^2),
  which includes ODE's 1 kg m^2 per axis for each of the two zero-inertia
  lift-point links, all on the hull body at zero deflection. The flap and
  stick bodies carry 1 g per geom: the servos set their joints
  kinematically every step, and moving real masses that way would push
  the hull without a reaction (a spurious 0.13 N upward at rest with the
  stick's 1.8 kg). Their masses' own swing is what this leaves out: the
  stick's centre of mass sits 0.011 m off its hinge (at most 0.35 N m at
  full tilt), a flap's 0.113 kg 0.125 m behind its hinge (0.1 N m at
  45 deg), against the pendulum's 35 N m/rad (tests/physics/plants.rs
  checks the composite). The gondola and tail springs are rigid here (gv
  2.2: stiff next to the pendulum; dropped).
-->
<mujoco model="blimp-gazebo">
  <compiler angle="radian" autolimits="true"/>
  <!-- gv 8: the coil test's world, 150 Hz and g = 9.8. -->
  <option timestep="0.006666666666666667" gravity="0 0 -9.8" density="0" viscosity="0" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.35 0.45 0.35" rgb2="0.30 0.40 0.30" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="50 50"/>
    <material name="envelope" rgba="0.9 0.85 0.8 0.9"/>
    <material name="fin" rgba="0.2 0.3 0.8 1"/>
    <material name="flap" rgba="0.9 0.5 0.1 1"/>
    <material name="gear" rgba="0.25 0.25 0.25 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
    <site size="0.03" rgba="1 0 0 0.5" group="4"/>
    <!-- The servo joints are set kinematically every physics step (plant
         term servos=kinematic); these PD servos only hold them in between,
         as ODE's joint motor did. URDF flap limit +-60 deg. -->
    <default class="flap">
      <joint type="hinge" range="-1.0472 1.0472" armature="0.02"/>
      <general gaintype="fixed" gainprm="40" biastype="affine" biasprm="0 -40 -2.2" ctrlrange="-1.0472 1.0472"/>
    </default>
  </default>

  <custom>
    <!-- Which form of each plugin term this plant uses (src/physics/terms.rs). -->
    <text name="plant" data="gazebo"/>
    <text name="plant_terms" data="buoyancy=gazebo_dynamicvolume aero=gazebo_liftdrag added_mass=off motors=gazebo servos=kinematic wind=gazebo_normwind"/>

    <!-- finliftdrag's air density (gv 5.1), thinned with altitude by the plugin. -->
    <numeric name="air_density" data="1.2041"/>

    <!-- Buoyancy (gv 4): helium mass m_He = 10 + b (1.723 - 10) kg, as the
         test's deflate_blimp.sh sets it for buoyancy level b (values at
         b = 0 and b = 1); the plugin's reference altitude, m (the xacro's
         value is read under another name, so the default 341 applies). -->
    <numeric name="gz_helium_mass_kg" data="10 1.723"/>
    <numeric name="gz_reference_altitude_m" data="341"/>

    <!-- finliftdrag instances (gv 5.1): per family
         area m^2, alpha_stall deg, cl0, cl1, cl2, cw0, cw1, cw2, radial (1/0).
         The plugin derives its slopes from these. Sites named
         liftdrag_<family>... carry the instances; a site's x axis is the
         instance's "forward", its z axis its "upward" (gv 5.1 table). -->
    <numeric name="gz_liftdrag_hull_front" data="1.57 22 0 1.2 0 0.08 0.6 1.2 1"/>
    <numeric name="gz_liftdrag_hull_aft" data="1.57 22 0 1.2 0 0 0.6 1.2 1"/>
    <numeric name="gz_liftdrag_fin" data="0.16 22 0 0.6 0 0.075 0.6375 1.2 0"/>
    <numeric name="gz_liftdrag_flap" data="0.16 22 0 2.0 0 0 0.6 1.2 0"/>

    <!-- Servos (gv 3.1, 2.3): flaps commanded to +-45 deg, stick to
         -100 deg x epsilon, both slewing at the URDF's 2 rad/s. -->
    <numeric name="flap_max_rad" data="0.785398"/>
    <numeric name="flap_rate_rad_s" data="2.0"/>
    <numeric name="stick_max_rad" data="1.745329"/>
    <numeric name="stick_rate_rad_s" data="2.0"/>

    <!-- Motors (gv 3.2): thrust k w|w| with k = 3.71178707e-3 N s^2 and
         w = 50 delta rad/s per main motor, 15 zeta rad/s for the tail rotor:
         9.2795 N and 0.8351 N at full command; 1 s time constant on w. -->
    <numeric name="main_thrust_max_n" data="9.27946768"/>
    <numeric name="tail_thrust_max_n" data="0.83515209"/>
    <numeric name="motor_tau_s" data="1.0"/>

    <!-- The paper protocol's applied-thrust cap on this vehicle, 1 = none.
         IDENTIFIED against the authors' three logged flights: replaying
         their logged commands open loop on this plant from the same
         altitude reproduces the logged climb only when the thrust is the
         mixer's delta (0.6 PID, 0.77 mean H-infinity-PPO); with the test
         script's |delta| <= 0.4 the vehicle cannot climb at all
         (docs/physics.md, "The gazebo plant"). test.py's clamp did not act
         in the logged runs. -->
    <numeric name="paper_thrust_max" data="1.0"/>

    <!-- Turbulence (gv 7): MIL-F-8785C low-altitude Dryden at the normwind
         plugin's fixed W20 = 1.0 m/s (3.28 ft/s), its time scale from that
         same 1 m/s, whatever the mean wind. -->
    <numeric name="gz_turbulence_w20_mps" data="1.0"/>
    <numeric name="dryden_min_airspeed_mps" data="1.0"/>
    <numeric name="dryden_altitude_range_m" data="3.048 304.8"/>
    <numeric name="dryden_sample_s" data="0.05"/>
    <!-- Identified (gv 10 item 2: unknown): the loop's delay from a command
         to the actuators, 37 physics steps. After every waypoint hit of the
         two logged flights the course rate of the measured point dips (the
         fin swings out) and then turns; the latency that puts that dip's
         minimum and its half-depth onset at the logged rows after the hit
         (mean over the hits, H-infinity and PID, seeds 0-2) is 0.247 s
         (sum of squared row errors 21.7 / 0.98 / 0.18 / 0.10 / 0.23 / 1.17
         at 0 / 0.2 / 0.233 / 0.247 / 0.267 / 0.3 s). It stands for the
         whole loop: LibrePilot's relay of the pose (a fifth of the logged
         rows repeat the previous position) and of the actuator command;
         docs/physics.md. -->
    <numeric name="actuator_latency_s" data="0.24666666666666667"/>
  </custom>

  <worldbody>
    <light name="sun" pos="0 0 300" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="500 500 1" material="grid"/>

    <body name="hull" pos="0 0 100">
      <freejoint name="root"/>
      <!-- The composite minus the servo bodies' grams (see the header). -->
      <inertial pos="0.032294 0 -0.319767" mass="11.2705" fullinertia="10.10307 27.17609 24.51892 0 3.43405 0"/>
      <!-- Visual only: the body's inertial element above carries the mass. -->
      <geom name="envelope" type="ellipsoid" size="2.5 1 1" material="envelope"/>
      <geom name="gondola" type="box" pos="1.0 0 -1.05" size="0.21 0.08 0.10" material="gear"/>
      <geom name="nose_ballast" type="sphere" pos="2.5 0 0" size="0.04" material="gear"/>
      <geom name="fin_top" type="box" pos="-1.5 0 0.83" size="0.275 0.01 0.24" material="fin"/>
      <geom name="fin_bottom" type="box" pos="-1.5 0 -0.83" size="0.275 0.01 0.24" material="fin"/>
      <geom name="fin_left" type="box" pos="-1.5 0.83 0" size="0.275 0.24 0.01" material="fin"/>
      <geom name="fin_right" type="box" pos="-1.5 -0.83 0" size="0.275 0.24 0.01" material="fin"/>
      <geom name="tail_motor" type="cylinder" pos="-1.565 0.01 -0.855" zaxis="0 1 0" size="0.005 0.125" material="gear"/>

      <site name="cb" pos="0 0 0"/>
      <!-- The buoyancy plugin reads the model pose, i.e. base_link (the gondola). -->
      <site name="base_link" pos="1.0 0 -1.15"/>
      <!-- Where the vehicle measures its position, the point the controllers
           and the logs see: the top fixed fin's link origin, base (-2.50, 0,
           1.98). The test's position reaches the RL env as LibrePilot's pose
           (machine_0/pose), which the flight controller takes unfiltered from
           the HITL state; the authors' HITL launch (blimp_only_gcshitl.launch)
           feeds that from the odometry sensor "tail" on top_rud_part1_link
           (description_sensor.xacro; topic tail/position). Not in gv. -->
      <site name="position_sensor" pos="-1.5 0 0.83"/>
      <!-- Radial hull lift points at their original stations (gv 5.1). -->
      <site name="hull_lift_front" pos="2.0 0 0"/>
      <site name="hull_lift_aft" pos="-0.3 0 0"/>
      <!-- Fixed fins: upward -y (vertical fins) and +z (horizontal fins). -->
      <site name="fin_top" pos="-1.5 0 0.83" zaxis="0 -1 0"/>
      <site name="fin_bottom" pos="-1.5 0 -0.83" zaxis="0 -1 0"/>
      <site name="fin_left" pos="-1.5 0.83 0"/>
      <site name="fin_right" pos="-1.5 -0.83 0"/>
      <!-- Tail rotor (gv 3.2): pushes to -y for positive rudder. -->
      <site name="tail_rotor" pos="-1.565 0.01 -0.855" zaxis="0 -1 0"/>

      <!-- Flaps hinge at x -1.78; their link origin (where finliftdrag takes
           the velocity) is the hinge, their centre of mass (where ODE applies
           the force) 0.125 m behind it. Same joint signs as models/blimp.xml. -->
      <body name="flap_top" pos="-1.78 0 0.83">
        <joint name="rudder_top" class="flap" axis="0 0 1"/>
        <geom name="flap_top" type="box" pos="-0.125 0 0" size="0.15 0.01 0.24" mass="0.001" material="flap"/>
        <site name="flap_top" pos="0 0 0" zaxis="0 -1 0"/>
      </body>
      <body name="flap_bottom" pos="-1.78 0 -0.83">
        <joint name="rudder_bottom" class="flap" axis="0 0 1"/>
        <geom name="flap_bottom" type="box" pos="-0.125 0 0" size="0.15 0.01 0.24" mass="0.001" material="flap"/>
        <site name="flap_bottom" pos="0 0 0" zaxis="0 -1 0"/>
      </body>
      <body name="flap_left" pos="-1.78 0.83 0">
        <joint name="elevator_left" class="flap" axis="0 1 0"/>
        <geom name="flap_left" type="box" pos="-0.125 0 0" size="0.15 0.24 0.01" mass="0.001" material="flap"/>
        <site name="flap_left" pos="0 0 0"/>
      </body>
      <body name="flap_right" pos="-1.78 -0.83 0">
        <joint name="elevator_right" class="flap" axis="0 1 0"/>
        <geom name="flap_right" type="box" pos="-0.125 0 0" size="0.15 0.24 0.01" mass="0.001" material="flap"/>
        <site name="flap_right" pos="0 0 0"/>
      </body>

      <!-- Thrust-vector stick at the pivot base (-0.08, 0, 0.03); a positive
           angle tilts the thrust backward; +-100 deg commanded, URDF limit
           +-100 deg (the joint range is a little wider so that the limit
           constraint never activates at full command). -->
      <body name="stick" pos="0.92 0 -1.12">
        <joint name="stick" type="hinge" axis="0 -1 0" range="-1.8 1.8" armature="0.05"/>
        <geom name="stick" type="cylinder" fromto="0 -0.375 0 0 0.375 0" size="0.01" mass="0.001" material="gear"/>
        <geom name="pod_left" type="cylinder" pos="0 0.375 0.02" size="0.2075 0.015" mass="0.001" material="gear"/>
        <geom name="pod_right" type="cylinder" pos="0 -0.375 0.02" size="0.2075 0.015" mass="0.001" material="gear"/>
        <geom name="blade_left" type="cylinder" pos="0 0.375 0.025" zaxis="1 0 0" size="0.01 0.195" mass="0.001" material="gear"/>
        <geom name="blade_right" type="cylinder" pos="0 -0.375 0.025" zaxis="1 0 0" size="0.01 0.195" mass="0.001" material="gear"/>
        <site name="prop_left" pos="0 0.375 0.025"/>
        <site name="prop_right" pos="0 -0.375 0.025"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="rudder_top" class="flap" joint="rudder_top"/>
    <general name="rudder_bottom" class="flap" joint="rudder_bottom"/>
    <general name="elevator_left" class="flap" joint="elevator_left"/>
    <general name="elevator_right" class="flap" joint="elevator_right"/>
    <general name="stick" joint="stick" gaintype="fixed" gainprm="40" biastype="affine" biasprm="0 -40 -3.0" ctrlrange="-1.8 1.8"/>
  </actuator>
</mujoco>
