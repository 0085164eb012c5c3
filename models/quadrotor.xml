<!--
  quadbug_mj vehicle: the quadrotor of Table 1 of the paper (Bouabdallah's OS4,
  ref. [20] of the paper), as one free rigid body. This file holds no scene: maps
  are scenes the vehicle is attached to at run time (quadbug_mj/world.py).

  Frames: world z up (MuJoCo's); body x forward, z along the thrust.
  Rotors, "plus" configuration, numbered so that eq. 2-3 of the paper give positive
  body torques for positive U2, U3 in a z-up frame:
      rotor1 at (-l, 0)   rotor2 at (0, -l)   rotor3 at (+l, 0)   rotor4 at (0, +l)
  so roll torque = l (T4 - T2) = l U2 and pitch torque = l (T1 - T3) = l U3.

  Every number that the code uses is read from the compiled model
  (quadbug_mj/vehicle.py); tests/test_vehicle.py checks it against Table 1.
-->
<mujoco model="quadbug_quadrotor">
  <compiler angle="radian" autolimits="true"/>
  <!-- 0.002 s divides the paper's control period Ts = 0.02 s exactly (10 substeps). -->
  <option timestep="0.002" gravity="0 0 -9.81" density="0" viscosity="0"/>

  <custom>
    <!-- Table 1 of the paper. kf: thrust coefficient, T = kf W^2 [N s^2].
         drag: rotor drag (reaction torque) coefficient, Q = d W^2 [N m s^2].
         rotor_inertia: Jr [kg m^2], for the gyroscopic term of eq. 7.
         propeller_radius [m]. -->
    <numeric name="kf" data="3.13e-5"/>
    <numeric name="drag" data="7.5e-7"/>
    <numeric name="rotor_inertia" data="6e-5"/>
    <numeric name="propeller_radius" data="0.15"/>
  </custom>

  <default>
    <default class="quadrotor">
      <!-- Collision geoms: contype 1 / conaffinity 1 collide with map geoms (MuJoCo defaults).
           Their mass is ignored: the body has an explicit inertial from Table 1. -->
      <geom rgba="0.25 0.25 0.28 1" group="0"/>
      <default class="arm">
        <geom type="capsule" size="0.012"/>
      </default>
      <default class="rotor_disc">
        <!-- propeller disc: radius 0.15 m (Table 1), 1 cm thick -->
        <geom type="cylinder" size="0.15 0.005" rgba="0.55 0.75 0.95 0.55"/>
      </default>
      <default class="ir">
        <!-- infrared distance sensor mounts: on a ring of radius l + R_rad = 0.38 m,
             the circle that circumscribes every part of the vehicle, so a reading is
             the free distance beyond the vehicle's outermost extent. -->
        <site type="sphere" size="0.012" rgba="1 0.35 0.1 1" group="3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="quadrotor" childclass="quadrotor">
      <freejoint name="root"/>
      <!-- Table 1: m = 0.650 kg, Ixx = Iyy = 7.5e-3, Izz = 1.3e-2 kg m^2 -->
      <inertial pos="0 0 0" mass="0.65" diaginertia="7.5e-3 7.5e-3 1.3e-2"/>
      <geom name="hub" type="box" size="0.06 0.06 0.025"/>
      <!-- arms: length l = 0.23 m (Table 1) from the centre to each rotor axis -->
      <geom name="arm_x" class="arm" fromto="-0.23 0 0 0.23 0 0"/>
      <geom name="arm_y" class="arm" fromto="0 -0.23 0 0 0.23 0"/>
      <geom name="rotor1_disc" class="rotor_disc" pos="-0.23 0 0.03"/>
      <geom name="rotor2_disc" class="rotor_disc" pos="0 -0.23 0.03"/>
      <geom name="rotor3_disc" class="rotor_disc" pos="0.23 0 0.03"/>
      <geom name="rotor4_disc" class="rotor_disc" pos="0 0.23 0.03"/>
      <!-- rotor sites: where thrust and reaction torque act (thrust along body +z) -->
      <site name="rotor1" pos="-0.23 0 0.03" size="0.01"/>
      <site name="rotor2" pos="0 -0.23 0.03" size="0.01"/>
      <site name="rotor3" pos="0.23 0 0.03" size="0.01"/>
      <site name="rotor4" pos="0 0.23 0.03" size="0.01"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <!-- 32 horizontal infrared distance sensors every 11.25 degrees (body frame);
           a rangefinder measures along its site's +z axis, here pointing outwards.
           Why 32: a ray sees only what lies on it. With 16 rays (22.5 deg apart) a
           convex corner met head-on between two rays was seen only 0.25 m beyond
           the vehicle instead of 0.4 m, too late to stop from 1 m/s at the standoff
           (a collision in scenario 2 with the goal moved); 32 halve that blind
           wedge. They cost 0.2 us a ray, once per control period. -->
      <site name="ir00" pos="0.38 0 0" zaxis="1 0 0" class="ir"/>
      <site name="ir01" pos="0.372698407 0.0741343224 0" zaxis="0.980785280403 0.195090322016 0" class="ir"/>
      <site name="ir02" pos="0.351074222 0.145419704 0" zaxis="0.923879532511 0.382683432365 0" class="ir"/>
      <site name="ir03" pos="0.315958453 0.211116689 0" zaxis="0.831469612303 0.55557023302 0" class="ir"/>
      <site name="ir04" pos="0.268700577 0.268700577 0" zaxis="0.707106781187 0.707106781187 0" class="ir"/>
      <site name="ir05" pos="0.211116689 0.315958453 0" zaxis="0.55557023302 0.831469612303 0" class="ir"/>
      <site name="ir06" pos="0.145419704 0.351074222 0" zaxis="0.382683432365 0.923879532511 0" class="ir"/>
      <site name="ir07" pos="0.0741343224 0.372698407 0" zaxis="0.195090322016 0.980785280403 0" class="ir"/>
      <site name="ir08" pos="0 0.38 0" zaxis="0 1 0" class="ir"/>
      <site name="ir09" pos="-0.0741343224 0.372698407 0" zaxis="-0.195090322016 0.980785280403 0" class="ir"/>
      <site name="ir10" pos="-0.145419704 0.351074222 0" zaxis="-0.382683432365 0.923879532511 0" class="ir"/>
      <site name="ir11" pos="-0.211116689 0.315958453 0" zaxis="-0.55557023302 0.831469612303 0" class="ir"/>
      <site name="ir12" pos="-0.268700577 0.268700577 0" zaxis="-0.707106781187 0.707106781187 0" class="ir"/>
      <site name="ir13" pos="-0.315958453 0.211116689 0" zaxis="-0.831469612303 0.55557023302 0" class="ir"/>
      <site name="ir14" pos="-0.351074222 0.145419704 0" zaxis="-0.923879532511 0.382683432365 0" class="ir"/>
      <site name="ir15" pos="-0.372698407 0.0741343224 0" zaxis="-0.980785280403 0.195090322016 0" class="ir"/>
      <site name="ir16" pos="-0.38 0 0" zaxis="-1 0 0" class="ir"/>
      <site name="ir17" pos="-0.372698407 -0.0741343224 0" zaxis="-0.980785280403 -0.195090322016 0" class="ir"/>
      <site name="ir18" pos="-0.351074222 -0.145419704 0" zaxis="-0.923879532511 -0.382683432365 0" class="ir"/>
      <site name="ir19" pos="-0.315958453 -0.211116689 0" zaxis="-0.831469612303 -0.55557023302 0" class="ir"/>
      <site name="ir20" pos="-0.268700577 -0.268700577 0" zaxis="-0.707106781187 -0.707106781187 0" class="ir"/>
      <site name="ir21" pos="-0.211116689 -0.315958453 0" zaxis="-0.55557023302 -0.831469612303 0" class="ir"/>
      <site name="ir22" pos="-0.145419704 -0.351074222 0" zaxis="-0.382683432365 -0.923879532511 0" class="ir"/>
      <site name="ir23" pos="-0.0741343224 -0.372698407 0" zaxis="-0.195090322016 -0.980785280403 0" class="ir"/>
      <site name="ir24" pos="0 -0.38 0" zaxis="0 -1 0" class="ir"/>
      <site name="ir25" pos="0.0741343224 -0.372698407 0" zaxis="0.195090322016 -0.980785280403 0" class="ir"/>
      <site name="ir26" pos="0.145419704 -0.351074222 0" zaxis="0.382683432365 -0.923879532511 0" class="ir"/>
      <site name="ir27" pos="0.211116689 -0.315958453 0" zaxis="0.55557023302 -0.831469612303 0" class="ir"/>
      <site name="ir28" pos="0.268700577 -0.268700577 0" zaxis="0.707106781187 -0.707106781187 0" class="ir"/>
      <site name="ir29" pos="0.315958453 -0.211116689 0" zaxis="0.831469612303 -0.55557023302 0" class="ir"/>
      <site name="ir30" pos="0.351074222 -0.145419704 0" zaxis="0.923879532511 -0.382683432365 0" class="ir"/>
      <site name="ir31" pos="0.372698407 -0.0741343224 0" zaxis="0.980785280403 -0.195090322016 0" class="ir"/>
    </body>
  </worldbody>

  <actuator>
    <!-- One actuator per rotor; its control is the rotor thrust T_i [N].
         gear (0 0 1 0 0 +-d/kf): a thrust T along the site's z axis, plus the rotor's
         drag reaction torque Q = d W^2 = (d/kf) T about z. d/kf = 7.5e-7/3.13e-5
         = 0.023961661341853 m. Rotors 1 and 3 push the body's yaw positive, 2 and 4
         negative, so U4 = (d/kf)(T1 - T2 + T3 - T4) as eq. 4 (with d, see the field notes).
         Thrust limit 3.18825 N a rotor = m g / 2: a thrust-to-weight ratio of 2, typical
         of multirotors and what leaves attitude authority at full collective; it is a
         rotor speed of sqrt(3.18825 / kf) = 319 rad/s. Rotors do not reverse: 0 N minimum. -->
    <general name="thrust1" site="rotor1" gear="0 0 1 0 0 0.023961661341853" ctrlrange="0 3.18825"/>
    <general name="thrust2" site="rotor2" gear="0 0 1 0 0 -0.023961661341853" ctrlrange="0 3.18825"/>
    <general name="thrust3" site="rotor3" gear="0 0 1 0 0 0.023961661341853" ctrlrange="0 3.18825"/>
    <general name="thrust4" site="rotor4" gear="0 0 1 0 0 -0.023961661341853" ctrlrange="0 3.18825"/>
  </actuator>

  <sensor>
    <!-- The paper's infrared distance sensors. cutoff is the sensor range; the map or the
         caller sets it (0.2-0.4 m in the paper). With a cutoff c MuJoCo reads c for a hit
         beyond c and -c for no hit (field notes); quadbug_mj/sensing.py handles both. -->
    <rangefinder name="ir00" site="ir00" cutoff="0.4"/>
    <rangefinder name="ir01" site="ir01" cutoff="0.4"/>
    <rangefinder name="ir02" site="ir02" cutoff="0.4"/>
    <rangefinder name="ir03" site="ir03" cutoff="0.4"/>
    <rangefinder name="ir04" site="ir04" cutoff="0.4"/>
    <rangefinder name="ir05" site="ir05" cutoff="0.4"/>
    <rangefinder name="ir06" site="ir06" cutoff="0.4"/>
    <rangefinder name="ir07" site="ir07" cutoff="0.4"/>
    <rangefinder name="ir08" site="ir08" cutoff="0.4"/>
    <rangefinder name="ir09" site="ir09" cutoff="0.4"/>
    <rangefinder name="ir10" site="ir10" cutoff="0.4"/>
    <rangefinder name="ir11" site="ir11" cutoff="0.4"/>
    <rangefinder name="ir12" site="ir12" cutoff="0.4"/>
    <rangefinder name="ir13" site="ir13" cutoff="0.4"/>
    <rangefinder name="ir14" site="ir14" cutoff="0.4"/>
    <rangefinder name="ir15" site="ir15" cutoff="0.4"/>
    <rangefinder name="ir16" site="ir16" cutoff="0.4"/>
    <rangefinder name="ir17" site="ir17" cutoff="0.4"/>
    <rangefinder name="ir18" site="ir18" cutoff="0.4"/>
    <rangefinder name="ir19" site="ir19" cutoff="0.4"/>
    <rangefinder name="ir20" site="ir20" cutoff="0.4"/>
    <rangefinder name="ir21" site="ir21" cutoff="0.4"/>
    <rangefinder name="ir22" site="ir22" cutoff="0.4"/>
    <rangefinder name="ir23" site="ir23" cutoff="0.4"/>
    <rangefinder name="ir24" site="ir24" cutoff="0.4"/>
    <rangefinder name="ir25" site="ir25" cutoff="0.4"/>
    <rangefinder name="ir26" site="ir26" cutoff="0.4"/>
    <rangefinder name="ir27" site="ir27" cutoff="0.4"/>
    <rangefinder name="ir28" site="ir28" cutoff="0.4"/>
    <rangefinder name="ir29" site="ir29" cutoff="0.4"/>
    <rangefinder name="ir30" site="ir30" cutoff="0.4"/>
    <rangefinder name="ir31" site="ir31" cutoff="0.4"/>
  </sensor>

  <!-- ==== inertial measurement unit (issue 9: the state estimator) ====
       At the body's centre of mass, axes along the body's (site "imu" above). The
       accelerometer reads the specific force (a - g) in the body frame [m/s^2]: +9.81
       along z when hovering; the gyro the body angular velocity [rad/s]. MuJoCo adds
       no noise (the `noise` attribute is metadata): quadbug_mj/disturbances seeds its
       own. Read by name: quadbug_mj/estimation. Kept in a block of its own. -->
  <sensor>
    <accelerometer name="imu_accel" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>

  <keyframe>
    <!-- hover at 5 m (the paper's flight altitude): each rotor carries m g / 4 = 1.5941250 N -->
    <key name="hover" qpos="0 0 5 1 0 0 0" ctrl="1.594125 1.594125 1.594125 1.594125"/>
  </keyframe>
</mujoco>
