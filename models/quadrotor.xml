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
    <!-- Aerodynamic drag (quadbug_mj/disturbances/drag.py), on whenever the air moves
         (wind, gusts, turbulence) or wind.drag = true; the paper's calm world has none.
         rotor_drag: k_r [N s/m per rad/s], the rotor-plane drag k_r sum_i Omega_i v
         (Faessler et al. 2018, RA-L 3(2); Kai et al. 2017): 0.40 N s/m at hover,
         inside the 0.3-0.5 N s/m measured on vehicles of this size.
         body_drag: rho C_d A / 2 at sea level [kg/m] along body x, y, z, a fixed shape
         (C_d 1.1 on 0.015 m^2 sideways, 0.030 m^2 from above). Neither reads the mass
         or the inertia: a model error leaves the drag as it is. -->
    <numeric name="rotor_drag" data="4.4e-4"/>
    <numeric name="body_drag" data="0.010 0.010 0.020"/>
    <!-- The infrared ring (quadbug_mj/sensing.py reads these; models/make_ir_ring.py
         writes the sites and rangefinders below from them). ir_range [m]: the sensors'
         range beyond the ring, the paper's 0.4 m (section 3), the default of every map
         that does not set its own. ir_cone_half_angle [deg]: each sensor is a cone
         (real IR and time-of-flight rangers have a few to 25 deg) sampled by
         ir_rays_per_cone MuJoCo rays from the sensor's point, its axis ray first;
         a sensor reports its cone's nearest hit. 32 x 9 rays at 12 deg: the largest
         gap between neighbouring rays is 2.1 cm from 0.25 m to 0.4 m beyond the ring
         and 4.1 cm from 0.15 m (32 single rays: 9-15 cm), so a pole of 2 cm radius
         is seen from 0.15 m to the range; nearer the ring the sensors' points, 7.5 cm
         apart, leave up to 6 cm. -->
    <numeric name="ir_sensor_count" data="32"/>
    <numeric name="ir_ring_radius" data="0.38"/>
    <numeric name="ir_cone_half_angle" data="12"/>
    <numeric name="ir_rays_per_cone" data="9"/>
    <numeric name="ir_range" data="0.4"/>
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
      <default class="ir_ray">
        <!-- the other rays of a sensor's cone: same point as its axis site, hidden -->
        <site type="sphere" size="0.004" rgba="1 0.35 0.1 0.3" group="4"/>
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
      <!-- BEGIN IR RING SITES -->
      <site name="ir00" pos="0.38 0 0" zaxis="1 0 0" class="ir"/>
      <site name="ir00_r1" pos="0.38 0 0" zaxis="0.978147600734 -0.207911690818 0" class="ir_ray"/>
      <site name="ir00_r2" pos="0.38 0 0" zaxis="0.987688340595 -0.15643446504 0" class="ir_ray"/>
      <site name="ir00_r3" pos="0.38 0 0" zaxis="0.994521895368 -0.104528463268 0" class="ir_ray"/>
      <site name="ir00_r4" pos="0.38 0 0" zaxis="0.998629534755 -0.0523359562429 0" class="ir_ray"/>
      <site name="ir00_r5" pos="0.38 0 0" zaxis="0.998629534755 0.0523359562429 0" class="ir_ray"/>
      <site name="ir00_r6" pos="0.38 0 0" zaxis="0.994521895368 0.104528463268 0" class="ir_ray"/>
      <site name="ir00_r7" pos="0.38 0 0" zaxis="0.987688340595 0.15643446504 0" class="ir_ray"/>
      <site name="ir00_r8" pos="0.38 0 0" zaxis="0.978147600734 0.207911690818 0" class="ir_ray"/>
      <site name="ir01" pos="0.372698407 0.0741343224 0" zaxis="0.980785280403 0.195090322016 0" class="ir"/>
      <site name="ir01_r1" pos="0.372698407 0.0741343224 0" zaxis="0.999914327574 -0.0130895955713 0" class="ir_ray"/>
      <site name="ir01_r2" pos="0.372698407 0.0741343224 0" zaxis="0.999229036241 0.0392598157591 0" class="ir_ray"/>
      <site name="ir01_r3" pos="0.372698407 0.0741343224 0" zaxis="0.995804927575 0.0915016186634 0" class="ir_ray"/>
      <site name="ir01_r4" pos="0.372698407 0.0741343224 0" zaxis="0.98965138682 0.143492621991 0" class="ir_ray"/>
      <site name="ir01_r5" pos="0.372698407 0.0741343224 0" zaxis="0.969230909707 0.246153293029 0" class="ir_ray"/>
      <site name="ir01_r6" pos="0.372698407 0.0741343224 0" zaxis="0.955019944457 0.296541574976 0" class="ir_ray"/>
      <site name="ir01_r7" pos="0.372698407 0.0741343224 0" zaxis="0.938191335922 0.346117057077 0" class="ir_ray"/>
      <site name="ir01_r8" pos="0.372698407 0.0741343224 0" zaxis="0.918791210149 0.394743856384 0" class="ir_ray"/>
      <site name="ir02" pos="0.351074222 0.145419704 0" zaxis="0.923879532511 0.382683432365 0" class="ir"/>
      <site name="ir02_r1" pos="0.351074222 0.145419704 0" zaxis="0.983254907564 0.182235525492 0" class="ir_ray"/>
      <site name="ir02_r2" pos="0.351074222 0.145419704 0" zaxis="0.972369920398 0.233445363856 0" class="ir_ray"/>
      <site name="ir02_r3" pos="0.351074222 0.145419704 0" zaxis="0.958819734868 0.284015344704 0" class="ir_ray"/>
      <site name="ir02_r4" pos="0.351074222 0.145419704 0" zaxis="0.942641491092 0.333806859234 0" class="ir_ray"/>
      <site name="ir02_r5" pos="0.351074222 0.145419704 0" zaxis="0.90258528435 0.430511096808 0" class="ir_ray"/>
      <site name="ir02_r6" pos="0.351074222 0.145419704 0" zaxis="0.878817112662 0.47715876026 0" class="ir_ray"/>
      <site name="ir02_r7" pos="0.351074222 0.145419704 0" zaxis="0.852640164354 0.522498564716 0" class="ir_ray"/>
      <site name="ir02_r8" pos="0.351074222 0.145419704 0" zaxis="0.824126188622 0.566406236925 0" class="ir_ray"/>
      <site name="ir03" pos="0.315958453 0.211116689 0" zaxis="0.831469612303 0.55557023302 0" class="ir"/>
      <site name="ir03_r1" pos="0.315958453 0.211116689 0" zaxis="0.928809552872 0.37055743751 0" class="ir_ray"/>
      <site name="ir03_r2" pos="0.315958453 0.211116689 0" zaxis="0.908143173825 0.418659737537 0" class="ir_ray"/>
      <site name="ir03_r3" pos="0.315958453 0.211116689 0" zaxis="0.884987637463 0.465614520325 0" class="ir_ray"/>
      <site name="ir03_r4" pos="0.315958453 0.211116689 0" zaxis="0.859406411501 0.511293086077 0" class="ir_ray"/>
      <site name="ir03_r5" pos="0.315958453 0.211116689 0" zaxis="0.801253812691 0.598324600571 0" class="ir_ray"/>
      <site name="ir03_r6" pos="0.315958453 0.211116689 0" zaxis="0.768841832073 0.639439001981 0" class="ir_ray"/>
      <site name="ir03_r7" pos="0.315958453 0.211116689 0" zaxis="0.734322509436 0.678800745533 0" class="ir_ray"/>
      <site name="ir03_r8" pos="0.315958453 0.211116689 0" zaxis="0.697790459842 0.716301943425 0" class="ir_ray"/>
      <site name="ir04" pos="0.268700577 0.268700577 0" zaxis="0.707106781187 0.707106781187 0" class="ir"/>
      <site name="ir04_r1" pos="0.268700577 0.268700577 0" zaxis="0.838670567945 0.544639035015 0" class="ir_ray"/>
      <site name="ir04_r2" pos="0.268700577 0.268700577 0" zaxis="0.809016994375 0.587785252292 0" class="ir_ray"/>
      <site name="ir04_r3" pos="0.268700577 0.268700577 0" zaxis="0.777145961457 0.62932039105 0" class="ir_ray"/>
      <site name="ir04_r4" pos="0.268700577 0.268700577 0" zaxis="0.743144825477 0.669130606359 0" class="ir_ray"/>
      <site name="ir04_r5" pos="0.268700577 0.268700577 0" zaxis="0.669130606359 0.743144825477 0" class="ir_ray"/>
      <site name="ir04_r6" pos="0.268700577 0.268700577 0" zaxis="0.62932039105 0.777145961457 0" class="ir_ray"/>
      <site name="ir04_r7" pos="0.268700577 0.268700577 0" zaxis="0.587785252292 0.809016994375 0" class="ir_ray"/>
      <site name="ir04_r8" pos="0.268700577 0.268700577 0" zaxis="0.544639035015 0.838670567945 0" class="ir_ray"/>
      <site name="ir05" pos="0.211116689 0.315958453 0" zaxis="0.55557023302 0.831469612303 0" class="ir"/>
      <site name="ir05_r1" pos="0.211116689 0.315958453 0" zaxis="0.716301943425 0.697790459842 0" class="ir_ray"/>
      <site name="ir05_r2" pos="0.211116689 0.315958453 0" zaxis="0.678800745533 0.734322509436 0" class="ir_ray"/>
      <site name="ir05_r3" pos="0.211116689 0.315958453 0" zaxis="0.639439001981 0.768841832073 0" class="ir_ray"/>
      <site name="ir05_r4" pos="0.211116689 0.315958453 0" zaxis="0.598324600571 0.801253812691 0" class="ir_ray"/>
      <site name="ir05_r5" pos="0.211116689 0.315958453 0" zaxis="0.511293086077 0.859406411501 0" class="ir_ray"/>
      <site name="ir05_r6" pos="0.211116689 0.315958453 0" zaxis="0.465614520325 0.884987637463 0" class="ir_ray"/>
      <site name="ir05_r7" pos="0.211116689 0.315958453 0" zaxis="0.418659737537 0.908143173825 0" class="ir_ray"/>
      <site name="ir05_r8" pos="0.211116689 0.315958453 0" zaxis="0.37055743751 0.928809552872 0" class="ir_ray"/>
      <site name="ir06" pos="0.145419704 0.351074222 0" zaxis="0.382683432365 0.923879532511 0" class="ir"/>
      <site name="ir06_r1" pos="0.145419704 0.351074222 0" zaxis="0.566406236925 0.824126188622 0" class="ir_ray"/>
      <site name="ir06_r2" pos="0.145419704 0.351074222 0" zaxis="0.522498564716 0.852640164354 0" class="ir_ray"/>
      <site name="ir06_r3" pos="0.145419704 0.351074222 0" zaxis="0.47715876026 0.878817112662 0" class="ir_ray"/>
      <site name="ir06_r4" pos="0.145419704 0.351074222 0" zaxis="0.430511096808 0.90258528435 0" class="ir_ray"/>
      <site name="ir06_r5" pos="0.145419704 0.351074222 0" zaxis="0.333806859234 0.942641491092 0" class="ir_ray"/>
      <site name="ir06_r6" pos="0.145419704 0.351074222 0" zaxis="0.284015344704 0.958819734868 0" class="ir_ray"/>
      <site name="ir06_r7" pos="0.145419704 0.351074222 0" zaxis="0.233445363856 0.972369920398 0" class="ir_ray"/>
      <site name="ir06_r8" pos="0.145419704 0.351074222 0" zaxis="0.182235525492 0.983254907564 0" class="ir_ray"/>
      <site name="ir07" pos="0.0741343224 0.372698407 0" zaxis="0.195090322016 0.980785280403 0" class="ir"/>
      <site name="ir07_r1" pos="0.0741343224 0.372698407 0" zaxis="0.394743856384 0.918791210149 0" class="ir_ray"/>
      <site name="ir07_r2" pos="0.0741343224 0.372698407 0" zaxis="0.346117057077 0.938191335922 0" class="ir_ray"/>
      <site name="ir07_r3" pos="0.0741343224 0.372698407 0" zaxis="0.296541574976 0.955019944457 0" class="ir_ray"/>
      <site name="ir07_r4" pos="0.0741343224 0.372698407 0" zaxis="0.246153293029 0.969230909707 0" class="ir_ray"/>
      <site name="ir07_r5" pos="0.0741343224 0.372698407 0" zaxis="0.143492621991 0.98965138682 0" class="ir_ray"/>
      <site name="ir07_r6" pos="0.0741343224 0.372698407 0" zaxis="0.0915016186634 0.995804927575 0" class="ir_ray"/>
      <site name="ir07_r7" pos="0.0741343224 0.372698407 0" zaxis="0.0392598157591 0.999229036241 0" class="ir_ray"/>
      <site name="ir07_r8" pos="0.0741343224 0.372698407 0" zaxis="-0.0130895955713 0.999914327574 0" class="ir_ray"/>
      <site name="ir08" pos="2.32682892e-17 0.38 0" zaxis="6.12323399574e-17 1 0" class="ir"/>
      <site name="ir08_r1" pos="2.32682892e-17 0.38 0" zaxis="0.207911690818 0.978147600734 0" class="ir_ray"/>
      <site name="ir08_r2" pos="2.32682892e-17 0.38 0" zaxis="0.15643446504 0.987688340595 0" class="ir_ray"/>
      <site name="ir08_r3" pos="2.32682892e-17 0.38 0" zaxis="0.104528463268 0.994521895368 0" class="ir_ray"/>
      <site name="ir08_r4" pos="2.32682892e-17 0.38 0" zaxis="0.0523359562429 0.998629534755 0" class="ir_ray"/>
      <site name="ir08_r5" pos="2.32682892e-17 0.38 0" zaxis="-0.0523359562429 0.998629534755 0" class="ir_ray"/>
      <site name="ir08_r6" pos="2.32682892e-17 0.38 0" zaxis="-0.104528463268 0.994521895368 0" class="ir_ray"/>
      <site name="ir08_r7" pos="2.32682892e-17 0.38 0" zaxis="-0.15643446504 0.987688340595 0" class="ir_ray"/>
      <site name="ir08_r8" pos="2.32682892e-17 0.38 0" zaxis="-0.207911690818 0.978147600734 0" class="ir_ray"/>
      <site name="ir09" pos="-0.0741343224 0.372698407 0" zaxis="-0.195090322016 0.980785280403 0" class="ir"/>
      <site name="ir09_r1" pos="-0.0741343224 0.372698407 0" zaxis="0.0130895955713 0.999914327574 0" class="ir_ray"/>
      <site name="ir09_r2" pos="-0.0741343224 0.372698407 0" zaxis="-0.0392598157591 0.999229036241 0" class="ir_ray"/>
      <site name="ir09_r3" pos="-0.0741343224 0.372698407 0" zaxis="-0.0915016186634 0.995804927575 0" class="ir_ray"/>
      <site name="ir09_r4" pos="-0.0741343224 0.372698407 0" zaxis="-0.143492621991 0.98965138682 0" class="ir_ray"/>
      <site name="ir09_r5" pos="-0.0741343224 0.372698407 0" zaxis="-0.246153293029 0.969230909707 0" class="ir_ray"/>
      <site name="ir09_r6" pos="-0.0741343224 0.372698407 0" zaxis="-0.296541574976 0.955019944457 0" class="ir_ray"/>
      <site name="ir09_r7" pos="-0.0741343224 0.372698407 0" zaxis="-0.346117057077 0.938191335922 0" class="ir_ray"/>
      <site name="ir09_r8" pos="-0.0741343224 0.372698407 0" zaxis="-0.394743856384 0.918791210149 0" class="ir_ray"/>
      <site name="ir10" pos="-0.145419704 0.351074222 0" zaxis="-0.382683432365 0.923879532511 0" class="ir"/>
      <site name="ir10_r1" pos="-0.145419704 0.351074222 0" zaxis="-0.182235525492 0.983254907564 0" class="ir_ray"/>
      <site name="ir10_r2" pos="-0.145419704 0.351074222 0" zaxis="-0.233445363856 0.972369920398 0" class="ir_ray"/>
      <site name="ir10_r3" pos="-0.145419704 0.351074222 0" zaxis="-0.284015344704 0.958819734868 0" class="ir_ray"/>
      <site name="ir10_r4" pos="-0.145419704 0.351074222 0" zaxis="-0.333806859234 0.942641491092 0" class="ir_ray"/>
      <site name="ir10_r5" pos="-0.145419704 0.351074222 0" zaxis="-0.430511096808 0.90258528435 0" class="ir_ray"/>
      <site name="ir10_r6" pos="-0.145419704 0.351074222 0" zaxis="-0.47715876026 0.878817112662 0" class="ir_ray"/>
      <site name="ir10_r7" pos="-0.145419704 0.351074222 0" zaxis="-0.522498564716 0.852640164354 0" class="ir_ray"/>
      <site name="ir10_r8" pos="-0.145419704 0.351074222 0" zaxis="-0.566406236925 0.824126188622 0" class="ir_ray"/>
      <site name="ir11" pos="-0.211116689 0.315958453 0" zaxis="-0.55557023302 0.831469612303 0" class="ir"/>
      <site name="ir11_r1" pos="-0.211116689 0.315958453 0" zaxis="-0.37055743751 0.928809552872 0" class="ir_ray"/>
      <site name="ir11_r2" pos="-0.211116689 0.315958453 0" zaxis="-0.418659737537 0.908143173825 0" class="ir_ray"/>
      <site name="ir11_r3" pos="-0.211116689 0.315958453 0" zaxis="-0.465614520325 0.884987637463 0" class="ir_ray"/>
      <site name="ir11_r4" pos="-0.211116689 0.315958453 0" zaxis="-0.511293086077 0.859406411501 0" class="ir_ray"/>
      <site name="ir11_r5" pos="-0.211116689 0.315958453 0" zaxis="-0.598324600571 0.801253812691 0" class="ir_ray"/>
      <site name="ir11_r6" pos="-0.211116689 0.315958453 0" zaxis="-0.639439001981 0.768841832073 0" class="ir_ray"/>
      <site name="ir11_r7" pos="-0.211116689 0.315958453 0" zaxis="-0.678800745533 0.734322509436 0" class="ir_ray"/>
      <site name="ir11_r8" pos="-0.211116689 0.315958453 0" zaxis="-0.716301943425 0.697790459842 0" class="ir_ray"/>
      <site name="ir12" pos="-0.268700577 0.268700577 0" zaxis="-0.707106781187 0.707106781187 0" class="ir"/>
      <site name="ir12_r1" pos="-0.268700577 0.268700577 0" zaxis="-0.544639035015 0.838670567945 0" class="ir_ray"/>
      <site name="ir12_r2" pos="-0.268700577 0.268700577 0" zaxis="-0.587785252292 0.809016994375 0" class="ir_ray"/>
      <site name="ir12_r3" pos="-0.268700577 0.268700577 0" zaxis="-0.62932039105 0.777145961457 0" class="ir_ray"/>
      <site name="ir12_r4" pos="-0.268700577 0.268700577 0" zaxis="-0.669130606359 0.743144825477 0" class="ir_ray"/>
      <site name="ir12_r5" pos="-0.268700577 0.268700577 0" zaxis="-0.743144825477 0.669130606359 0" class="ir_ray"/>
      <site name="ir12_r6" pos="-0.268700577 0.268700577 0" zaxis="-0.777145961457 0.62932039105 0" class="ir_ray"/>
      <site name="ir12_r7" pos="-0.268700577 0.268700577 0" zaxis="-0.809016994375 0.587785252292 0" class="ir_ray"/>
      <site name="ir12_r8" pos="-0.268700577 0.268700577 0" zaxis="-0.838670567945 0.544639035015 0" class="ir_ray"/>
      <site name="ir13" pos="-0.315958453 0.211116689 0" zaxis="-0.831469612303 0.55557023302 0" class="ir"/>
      <site name="ir13_r1" pos="-0.315958453 0.211116689 0" zaxis="-0.697790459842 0.716301943425 0" class="ir_ray"/>
      <site name="ir13_r2" pos="-0.315958453 0.211116689 0" zaxis="-0.734322509436 0.678800745533 0" class="ir_ray"/>
      <site name="ir13_r3" pos="-0.315958453 0.211116689 0" zaxis="-0.768841832073 0.639439001981 0" class="ir_ray"/>
      <site name="ir13_r4" pos="-0.315958453 0.211116689 0" zaxis="-0.801253812691 0.598324600571 0" class="ir_ray"/>
      <site name="ir13_r5" pos="-0.315958453 0.211116689 0" zaxis="-0.859406411501 0.511293086077 0" class="ir_ray"/>
      <site name="ir13_r6" pos="-0.315958453 0.211116689 0" zaxis="-0.884987637463 0.465614520325 0" class="ir_ray"/>
      <site name="ir13_r7" pos="-0.315958453 0.211116689 0" zaxis="-0.908143173825 0.418659737537 0" class="ir_ray"/>
      <site name="ir13_r8" pos="-0.315958453 0.211116689 0" zaxis="-0.928809552872 0.37055743751 0" class="ir_ray"/>
      <site name="ir14" pos="-0.351074222 0.145419704 0" zaxis="-0.923879532511 0.382683432365 0" class="ir"/>
      <site name="ir14_r1" pos="-0.351074222 0.145419704 0" zaxis="-0.824126188622 0.566406236925 0" class="ir_ray"/>
      <site name="ir14_r2" pos="-0.351074222 0.145419704 0" zaxis="-0.852640164354 0.522498564716 0" class="ir_ray"/>
      <site name="ir14_r3" pos="-0.351074222 0.145419704 0" zaxis="-0.878817112662 0.47715876026 0" class="ir_ray"/>
      <site name="ir14_r4" pos="-0.351074222 0.145419704 0" zaxis="-0.90258528435 0.430511096808 0" class="ir_ray"/>
      <site name="ir14_r5" pos="-0.351074222 0.145419704 0" zaxis="-0.942641491092 0.333806859234 0" class="ir_ray"/>
      <site name="ir14_r6" pos="-0.351074222 0.145419704 0" zaxis="-0.958819734868 0.284015344704 0" class="ir_ray"/>
      <site name="ir14_r7" pos="-0.351074222 0.145419704 0" zaxis="-0.972369920398 0.233445363856 0" class="ir_ray"/>
      <site name="ir14_r8" pos="-0.351074222 0.145419704 0" zaxis="-0.983254907564 0.182235525492 0" class="ir_ray"/>
      <site name="ir15" pos="-0.372698407 0.0741343224 0" zaxis="-0.980785280403 0.195090322016 0" class="ir"/>
      <site name="ir15_r1" pos="-0.372698407 0.0741343224 0" zaxis="-0.918791210149 0.394743856384 0" class="ir_ray"/>
      <site name="ir15_r2" pos="-0.372698407 0.0741343224 0" zaxis="-0.938191335922 0.346117057077 0" class="ir_ray"/>
      <site name="ir15_r3" pos="-0.372698407 0.0741343224 0" zaxis="-0.955019944457 0.296541574976 0" class="ir_ray"/>
      <site name="ir15_r4" pos="-0.372698407 0.0741343224 0" zaxis="-0.969230909707 0.246153293029 0" class="ir_ray"/>
      <site name="ir15_r5" pos="-0.372698407 0.0741343224 0" zaxis="-0.98965138682 0.143492621991 0" class="ir_ray"/>
      <site name="ir15_r6" pos="-0.372698407 0.0741343224 0" zaxis="-0.995804927575 0.0915016186634 0" class="ir_ray"/>
      <site name="ir15_r7" pos="-0.372698407 0.0741343224 0" zaxis="-0.999229036241 0.0392598157591 0" class="ir_ray"/>
      <site name="ir15_r8" pos="-0.372698407 0.0741343224 0" zaxis="-0.999914327574 -0.0130895955713 0" class="ir_ray"/>
      <site name="ir16" pos="-0.38 4.65365784e-17 0" zaxis="-1 1.22464679915e-16 0" class="ir"/>
      <site name="ir16_r1" pos="-0.38 4.65365784e-17 0" zaxis="-0.978147600734 0.207911690818 0" class="ir_ray"/>
      <site name="ir16_r2" pos="-0.38 4.65365784e-17 0" zaxis="-0.987688340595 0.15643446504 0" class="ir_ray"/>
      <site name="ir16_r3" pos="-0.38 4.65365784e-17 0" zaxis="-0.994521895368 0.104528463268 0" class="ir_ray"/>
      <site name="ir16_r4" pos="-0.38 4.65365784e-17 0" zaxis="-0.998629534755 0.0523359562429 0" class="ir_ray"/>
      <site name="ir16_r5" pos="-0.38 4.65365784e-17 0" zaxis="-0.998629534755 -0.0523359562429 0" class="ir_ray"/>
      <site name="ir16_r6" pos="-0.38 4.65365784e-17 0" zaxis="-0.994521895368 -0.104528463268 0" class="ir_ray"/>
      <site name="ir16_r7" pos="-0.38 4.65365784e-17 0" zaxis="-0.987688340595 -0.15643446504 0" class="ir_ray"/>
      <site name="ir16_r8" pos="-0.38 4.65365784e-17 0" zaxis="-0.978147600734 -0.207911690818 0" class="ir_ray"/>
      <site name="ir17" pos="-0.372698407 -0.0741343224 0" zaxis="-0.980785280403 -0.195090322016 0" class="ir"/>
      <site name="ir17_r1" pos="-0.372698407 -0.0741343224 0" zaxis="-0.999914327574 0.0130895955713 0" class="ir_ray"/>
      <site name="ir17_r2" pos="-0.372698407 -0.0741343224 0" zaxis="-0.999229036241 -0.0392598157591 0" class="ir_ray"/>
      <site name="ir17_r3" pos="-0.372698407 -0.0741343224 0" zaxis="-0.995804927575 -0.0915016186634 0" class="ir_ray"/>
      <site name="ir17_r4" pos="-0.372698407 -0.0741343224 0" zaxis="-0.98965138682 -0.143492621991 0" class="ir_ray"/>
      <site name="ir17_r5" pos="-0.372698407 -0.0741343224 0" zaxis="-0.969230909707 -0.246153293029 0" class="ir_ray"/>
      <site name="ir17_r6" pos="-0.372698407 -0.0741343224 0" zaxis="-0.955019944457 -0.296541574976 0" class="ir_ray"/>
      <site name="ir17_r7" pos="-0.372698407 -0.0741343224 0" zaxis="-0.938191335922 -0.346117057077 0" class="ir_ray"/>
      <site name="ir17_r8" pos="-0.372698407 -0.0741343224 0" zaxis="-0.918791210149 -0.394743856384 0" class="ir_ray"/>
      <site name="ir18" pos="-0.351074222 -0.145419704 0" zaxis="-0.923879532511 -0.382683432365 0" class="ir"/>
      <site name="ir18_r1" pos="-0.351074222 -0.145419704 0" zaxis="-0.983254907564 -0.182235525492 0" class="ir_ray"/>
      <site name="ir18_r2" pos="-0.351074222 -0.145419704 0" zaxis="-0.972369920398 -0.233445363856 0" class="ir_ray"/>
      <site name="ir18_r3" pos="-0.351074222 -0.145419704 0" zaxis="-0.958819734868 -0.284015344704 0" class="ir_ray"/>
      <site name="ir18_r4" pos="-0.351074222 -0.145419704 0" zaxis="-0.942641491092 -0.333806859234 0" class="ir_ray"/>
      <site name="ir18_r5" pos="-0.351074222 -0.145419704 0" zaxis="-0.90258528435 -0.430511096808 0" class="ir_ray"/>
      <site name="ir18_r6" pos="-0.351074222 -0.145419704 0" zaxis="-0.878817112662 -0.47715876026 0" class="ir_ray"/>
      <site name="ir18_r7" pos="-0.351074222 -0.145419704 0" zaxis="-0.852640164354 -0.522498564716 0" class="ir_ray"/>
      <site name="ir18_r8" pos="-0.351074222 -0.145419704 0" zaxis="-0.824126188622 -0.566406236925 0" class="ir_ray"/>
      <site name="ir19" pos="-0.315958453 -0.211116689 0" zaxis="-0.831469612303 -0.55557023302 0" class="ir"/>
      <site name="ir19_r1" pos="-0.315958453 -0.211116689 0" zaxis="-0.928809552872 -0.37055743751 0" class="ir_ray"/>
      <site name="ir19_r2" pos="-0.315958453 -0.211116689 0" zaxis="-0.908143173825 -0.418659737537 0" class="ir_ray"/>
      <site name="ir19_r3" pos="-0.315958453 -0.211116689 0" zaxis="-0.884987637463 -0.465614520325 0" class="ir_ray"/>
      <site name="ir19_r4" pos="-0.315958453 -0.211116689 0" zaxis="-0.859406411501 -0.511293086077 0" class="ir_ray"/>
      <site name="ir19_r5" pos="-0.315958453 -0.211116689 0" zaxis="-0.801253812691 -0.598324600571 0" class="ir_ray"/>
      <site name="ir19_r6" pos="-0.315958453 -0.211116689 0" zaxis="-0.768841832073 -0.639439001981 0" class="ir_ray"/>
      <site name="ir19_r7" pos="-0.315958453 -0.211116689 0" zaxis="-0.734322509436 -0.678800745533 0" class="ir_ray"/>
      <site name="ir19_r8" pos="-0.315958453 -0.211116689 0" zaxis="-0.697790459842 -0.716301943425 0" class="ir_ray"/>
      <site name="ir20" pos="-0.268700577 -0.268700577 0" zaxis="-0.707106781187 -0.707106781187 0" class="ir"/>
      <site name="ir20_r1" pos="-0.268700577 -0.268700577 0" zaxis="-0.838670567945 -0.544639035015 0" class="ir_ray"/>
      <site name="ir20_r2" pos="-0.268700577 -0.268700577 0" zaxis="-0.809016994375 -0.587785252292 0" class="ir_ray"/>
      <site name="ir20_r3" pos="-0.268700577 -0.268700577 0" zaxis="-0.777145961457 -0.62932039105 0" class="ir_ray"/>
      <site name="ir20_r4" pos="-0.268700577 -0.268700577 0" zaxis="-0.743144825477 -0.669130606359 0" class="ir_ray"/>
      <site name="ir20_r5" pos="-0.268700577 -0.268700577 0" zaxis="-0.669130606359 -0.743144825477 0" class="ir_ray"/>
      <site name="ir20_r6" pos="-0.268700577 -0.268700577 0" zaxis="-0.62932039105 -0.777145961457 0" class="ir_ray"/>
      <site name="ir20_r7" pos="-0.268700577 -0.268700577 0" zaxis="-0.587785252292 -0.809016994375 0" class="ir_ray"/>
      <site name="ir20_r8" pos="-0.268700577 -0.268700577 0" zaxis="-0.544639035015 -0.838670567945 0" class="ir_ray"/>
      <site name="ir21" pos="-0.211116689 -0.315958453 0" zaxis="-0.55557023302 -0.831469612303 0" class="ir"/>
      <site name="ir21_r1" pos="-0.211116689 -0.315958453 0" zaxis="-0.716301943425 -0.697790459842 0" class="ir_ray"/>
      <site name="ir21_r2" pos="-0.211116689 -0.315958453 0" zaxis="-0.678800745533 -0.734322509436 0" class="ir_ray"/>
      <site name="ir21_r3" pos="-0.211116689 -0.315958453 0" zaxis="-0.639439001981 -0.768841832073 0" class="ir_ray"/>
      <site name="ir21_r4" pos="-0.211116689 -0.315958453 0" zaxis="-0.598324600571 -0.801253812691 0" class="ir_ray"/>
      <site name="ir21_r5" pos="-0.211116689 -0.315958453 0" zaxis="-0.511293086077 -0.859406411501 0" class="ir_ray"/>
      <site name="ir21_r6" pos="-0.211116689 -0.315958453 0" zaxis="-0.465614520325 -0.884987637463 0" class="ir_ray"/>
      <site name="ir21_r7" pos="-0.211116689 -0.315958453 0" zaxis="-0.418659737537 -0.908143173825 0" class="ir_ray"/>
      <site name="ir21_r8" pos="-0.211116689 -0.315958453 0" zaxis="-0.37055743751 -0.928809552872 0" class="ir_ray"/>
      <site name="ir22" pos="-0.145419704 -0.351074222 0" zaxis="-0.382683432365 -0.923879532511 0" class="ir"/>
      <site name="ir22_r1" pos="-0.145419704 -0.351074222 0" zaxis="-0.566406236925 -0.824126188622 0" class="ir_ray"/>
      <site name="ir22_r2" pos="-0.145419704 -0.351074222 0" zaxis="-0.522498564716 -0.852640164354 0" class="ir_ray"/>
      <site name="ir22_r3" pos="-0.145419704 -0.351074222 0" zaxis="-0.47715876026 -0.878817112662 0" class="ir_ray"/>
      <site name="ir22_r4" pos="-0.145419704 -0.351074222 0" zaxis="-0.430511096808 -0.90258528435 0" class="ir_ray"/>
      <site name="ir22_r5" pos="-0.145419704 -0.351074222 0" zaxis="-0.333806859234 -0.942641491092 0" class="ir_ray"/>
      <site name="ir22_r6" pos="-0.145419704 -0.351074222 0" zaxis="-0.284015344704 -0.958819734868 0" class="ir_ray"/>
      <site name="ir22_r7" pos="-0.145419704 -0.351074222 0" zaxis="-0.233445363856 -0.972369920398 0" class="ir_ray"/>
      <site name="ir22_r8" pos="-0.145419704 -0.351074222 0" zaxis="-0.182235525492 -0.983254907564 0" class="ir_ray"/>
      <site name="ir23" pos="-0.0741343224 -0.372698407 0" zaxis="-0.195090322016 -0.980785280403 0" class="ir"/>
      <site name="ir23_r1" pos="-0.0741343224 -0.372698407 0" zaxis="-0.394743856384 -0.918791210149 0" class="ir_ray"/>
      <site name="ir23_r2" pos="-0.0741343224 -0.372698407 0" zaxis="-0.346117057077 -0.938191335922 0" class="ir_ray"/>
      <site name="ir23_r3" pos="-0.0741343224 -0.372698407 0" zaxis="-0.296541574976 -0.955019944457 0" class="ir_ray"/>
      <site name="ir23_r4" pos="-0.0741343224 -0.372698407 0" zaxis="-0.246153293029 -0.969230909707 0" class="ir_ray"/>
      <site name="ir23_r5" pos="-0.0741343224 -0.372698407 0" zaxis="-0.143492621991 -0.98965138682 0" class="ir_ray"/>
      <site name="ir23_r6" pos="-0.0741343224 -0.372698407 0" zaxis="-0.0915016186634 -0.995804927575 0" class="ir_ray"/>
      <site name="ir23_r7" pos="-0.0741343224 -0.372698407 0" zaxis="-0.0392598157591 -0.999229036241 0" class="ir_ray"/>
      <site name="ir23_r8" pos="-0.0741343224 -0.372698407 0" zaxis="0.0130895955713 -0.999914327574 0" class="ir_ray"/>
      <site name="ir24" pos="-6.98048676e-17 -0.38 0" zaxis="-1.83697019872e-16 -1 0" class="ir"/>
      <site name="ir24_r1" pos="-6.98048676e-17 -0.38 0" zaxis="-0.207911690818 -0.978147600734 0" class="ir_ray"/>
      <site name="ir24_r2" pos="-6.98048676e-17 -0.38 0" zaxis="-0.15643446504 -0.987688340595 0" class="ir_ray"/>
      <site name="ir24_r3" pos="-6.98048676e-17 -0.38 0" zaxis="-0.104528463268 -0.994521895368 0" class="ir_ray"/>
      <site name="ir24_r4" pos="-6.98048676e-17 -0.38 0" zaxis="-0.0523359562429 -0.998629534755 0" class="ir_ray"/>
      <site name="ir24_r5" pos="-6.98048676e-17 -0.38 0" zaxis="0.0523359562429 -0.998629534755 0" class="ir_ray"/>
      <site name="ir24_r6" pos="-6.98048676e-17 -0.38 0" zaxis="0.104528463268 -0.994521895368 0" class="ir_ray"/>
      <site name="ir24_r7" pos="-6.98048676e-17 -0.38 0" zaxis="0.15643446504 -0.987688340595 0" class="ir_ray"/>
      <site name="ir24_r8" pos="-6.98048676e-17 -0.38 0" zaxis="0.207911690818 -0.978147600734 0" class="ir_ray"/>
      <site name="ir25" pos="0.0741343224 -0.372698407 0" zaxis="0.195090322016 -0.980785280403 0" class="ir"/>
      <site name="ir25_r1" pos="0.0741343224 -0.372698407 0" zaxis="-0.0130895955713 -0.999914327574 0" class="ir_ray"/>
      <site name="ir25_r2" pos="0.0741343224 -0.372698407 0" zaxis="0.0392598157591 -0.999229036241 0" class="ir_ray"/>
      <site name="ir25_r3" pos="0.0741343224 -0.372698407 0" zaxis="0.0915016186634 -0.995804927575 0" class="ir_ray"/>
      <site name="ir25_r4" pos="0.0741343224 -0.372698407 0" zaxis="0.143492621991 -0.98965138682 0" class="ir_ray"/>
      <site name="ir25_r5" pos="0.0741343224 -0.372698407 0" zaxis="0.246153293029 -0.969230909707 0" class="ir_ray"/>
      <site name="ir25_r6" pos="0.0741343224 -0.372698407 0" zaxis="0.296541574976 -0.955019944457 0" class="ir_ray"/>
      <site name="ir25_r7" pos="0.0741343224 -0.372698407 0" zaxis="0.346117057077 -0.938191335922 0" class="ir_ray"/>
      <site name="ir25_r8" pos="0.0741343224 -0.372698407 0" zaxis="0.394743856384 -0.918791210149 0" class="ir_ray"/>
      <site name="ir26" pos="0.145419704 -0.351074222 0" zaxis="0.382683432365 -0.923879532511 0" class="ir"/>
      <site name="ir26_r1" pos="0.145419704 -0.351074222 0" zaxis="0.182235525492 -0.983254907564 0" class="ir_ray"/>
      <site name="ir26_r2" pos="0.145419704 -0.351074222 0" zaxis="0.233445363856 -0.972369920398 0" class="ir_ray"/>
      <site name="ir26_r3" pos="0.145419704 -0.351074222 0" zaxis="0.284015344704 -0.958819734868 0" class="ir_ray"/>
      <site name="ir26_r4" pos="0.145419704 -0.351074222 0" zaxis="0.333806859234 -0.942641491092 0" class="ir_ray"/>
      <site name="ir26_r5" pos="0.145419704 -0.351074222 0" zaxis="0.430511096808 -0.90258528435 0" class="ir_ray"/>
      <site name="ir26_r6" pos="0.145419704 -0.351074222 0" zaxis="0.47715876026 -0.878817112662 0" class="ir_ray"/>
      <site name="ir26_r7" pos="0.145419704 -0.351074222 0" zaxis="0.522498564716 -0.852640164354 0" class="ir_ray"/>
      <site name="ir26_r8" pos="0.145419704 -0.351074222 0" zaxis="0.566406236925 -0.824126188622 0" class="ir_ray"/>
      <site name="ir27" pos="0.211116689 -0.315958453 0" zaxis="0.55557023302 -0.831469612303 0" class="ir"/>
      <site name="ir27_r1" pos="0.211116689 -0.315958453 0" zaxis="0.37055743751 -0.928809552872 0" class="ir_ray"/>
      <site name="ir27_r2" pos="0.211116689 -0.315958453 0" zaxis="0.418659737537 -0.908143173825 0" class="ir_ray"/>
      <site name="ir27_r3" pos="0.211116689 -0.315958453 0" zaxis="0.465614520325 -0.884987637463 0" class="ir_ray"/>
      <site name="ir27_r4" pos="0.211116689 -0.315958453 0" zaxis="0.511293086077 -0.859406411501 0" class="ir_ray"/>
      <site name="ir27_r5" pos="0.211116689 -0.315958453 0" zaxis="0.598324600571 -0.801253812691 0" class="ir_ray"/>
      <site name="ir27_r6" pos="0.211116689 -0.315958453 0" zaxis="0.639439001981 -0.768841832073 0" class="ir_ray"/>
      <site name="ir27_r7" pos="0.211116689 -0.315958453 0" zaxis="0.678800745533 -0.734322509436 0" class="ir_ray"/>
      <site name="ir27_r8" pos="0.211116689 -0.315958453 0" zaxis="0.716301943425 -0.697790459842 0" class="ir_ray"/>
      <site name="ir28" pos="0.268700577 -0.268700577 0" zaxis="0.707106781187 -0.707106781187 0" class="ir"/>
      <site name="ir28_r1" pos="0.268700577 -0.268700577 0" zaxis="0.544639035015 -0.838670567945 0" class="ir_ray"/>
      <site name="ir28_r2" pos="0.268700577 -0.268700577 0" zaxis="0.587785252292 -0.809016994375 0" class="ir_ray"/>
      <site name="ir28_r3" pos="0.268700577 -0.268700577 0" zaxis="0.62932039105 -0.777145961457 0" class="ir_ray"/>
      <site name="ir28_r4" pos="0.268700577 -0.268700577 0" zaxis="0.669130606359 -0.743144825477 0" class="ir_ray"/>
      <site name="ir28_r5" pos="0.268700577 -0.268700577 0" zaxis="0.743144825477 -0.669130606359 0" class="ir_ray"/>
      <site name="ir28_r6" pos="0.268700577 -0.268700577 0" zaxis="0.777145961457 -0.62932039105 0" class="ir_ray"/>
      <site name="ir28_r7" pos="0.268700577 -0.268700577 0" zaxis="0.809016994375 -0.587785252292 0" class="ir_ray"/>
      <site name="ir28_r8" pos="0.268700577 -0.268700577 0" zaxis="0.838670567945 -0.544639035015 0" class="ir_ray"/>
      <site name="ir29" pos="0.315958453 -0.211116689 0" zaxis="0.831469612303 -0.55557023302 0" class="ir"/>
      <site name="ir29_r1" pos="0.315958453 -0.211116689 0" zaxis="0.697790459842 -0.716301943425 0" class="ir_ray"/>
      <site name="ir29_r2" pos="0.315958453 -0.211116689 0" zaxis="0.734322509436 -0.678800745533 0" class="ir_ray"/>
      <site name="ir29_r3" pos="0.315958453 -0.211116689 0" zaxis="0.768841832073 -0.639439001981 0" class="ir_ray"/>
      <site name="ir29_r4" pos="0.315958453 -0.211116689 0" zaxis="0.801253812691 -0.598324600571 0" class="ir_ray"/>
      <site name="ir29_r5" pos="0.315958453 -0.211116689 0" zaxis="0.859406411501 -0.511293086077 0" class="ir_ray"/>
      <site name="ir29_r6" pos="0.315958453 -0.211116689 0" zaxis="0.884987637463 -0.465614520325 0" class="ir_ray"/>
      <site name="ir29_r7" pos="0.315958453 -0.211116689 0" zaxis="0.908143173825 -0.418659737537 0" class="ir_ray"/>
      <site name="ir29_r8" pos="0.315958453 -0.211116689 0" zaxis="0.928809552872 -0.37055743751 0" class="ir_ray"/>
      <site name="ir30" pos="0.351074222 -0.145419704 0" zaxis="0.923879532511 -0.382683432365 0" class="ir"/>
      <site name="ir30_r1" pos="0.351074222 -0.145419704 0" zaxis="0.824126188622 -0.566406236925 0" class="ir_ray"/>
      <site name="ir30_r2" pos="0.351074222 -0.145419704 0" zaxis="0.852640164354 -0.522498564716 0" class="ir_ray"/>
      <site name="ir30_r3" pos="0.351074222 -0.145419704 0" zaxis="0.878817112662 -0.47715876026 0" class="ir_ray"/>
      <site name="ir30_r4" pos="0.351074222 -0.145419704 0" zaxis="0.90258528435 -0.430511096808 0" class="ir_ray"/>
      <site name="ir30_r5" pos="0.351074222 -0.145419704 0" zaxis="0.942641491092 -0.333806859234 0" class="ir_ray"/>
      <site name="ir30_r6" pos="0.351074222 -0.145419704 0" zaxis="0.958819734868 -0.284015344704 0" class="ir_ray"/>
      <site name="ir30_r7" pos="0.351074222 -0.145419704 0" zaxis="0.972369920398 -0.233445363856 0" class="ir_ray"/>
      <site name="ir30_r8" pos="0.351074222 -0.145419704 0" zaxis="0.983254907564 -0.182235525492 0" class="ir_ray"/>
      <site name="ir31" pos="0.372698407 -0.0741343224 0" zaxis="0.980785280403 -0.195090322016 0" class="ir"/>
      <site name="ir31_r1" pos="0.372698407 -0.0741343224 0" zaxis="0.918791210149 -0.394743856384 0" class="ir_ray"/>
      <site name="ir31_r2" pos="0.372698407 -0.0741343224 0" zaxis="0.938191335922 -0.346117057077 0" class="ir_ray"/>
      <site name="ir31_r3" pos="0.372698407 -0.0741343224 0" zaxis="0.955019944457 -0.296541574976 0" class="ir_ray"/>
      <site name="ir31_r4" pos="0.372698407 -0.0741343224 0" zaxis="0.969230909707 -0.246153293029 0" class="ir_ray"/>
      <site name="ir31_r5" pos="0.372698407 -0.0741343224 0" zaxis="0.98965138682 -0.143492621991 0" class="ir_ray"/>
      <site name="ir31_r6" pos="0.372698407 -0.0741343224 0" zaxis="0.995804927575 -0.0915016186634 0" class="ir_ray"/>
      <site name="ir31_r7" pos="0.372698407 -0.0741343224 0" zaxis="0.999229036241 -0.0392598157591 0" class="ir_ray"/>
      <site name="ir31_r8" pos="0.372698407 -0.0741343224 0" zaxis="0.999914327574 0.0130895955713 0" class="ir_ray"/>
      <!-- END IR RING SITES -->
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
    <!-- BEGIN IR RING SENSORS -->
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
    <rangefinder name="ir00_r1" site="ir00_r1" cutoff="0.4"/>
    <rangefinder name="ir00_r2" site="ir00_r2" cutoff="0.4"/>
    <rangefinder name="ir00_r3" site="ir00_r3" cutoff="0.4"/>
    <rangefinder name="ir00_r4" site="ir00_r4" cutoff="0.4"/>
    <rangefinder name="ir00_r5" site="ir00_r5" cutoff="0.4"/>
    <rangefinder name="ir00_r6" site="ir00_r6" cutoff="0.4"/>
    <rangefinder name="ir00_r7" site="ir00_r7" cutoff="0.4"/>
    <rangefinder name="ir00_r8" site="ir00_r8" cutoff="0.4"/>
    <rangefinder name="ir01_r1" site="ir01_r1" cutoff="0.4"/>
    <rangefinder name="ir01_r2" site="ir01_r2" cutoff="0.4"/>
    <rangefinder name="ir01_r3" site="ir01_r3" cutoff="0.4"/>
    <rangefinder name="ir01_r4" site="ir01_r4" cutoff="0.4"/>
    <rangefinder name="ir01_r5" site="ir01_r5" cutoff="0.4"/>
    <rangefinder name="ir01_r6" site="ir01_r6" cutoff="0.4"/>
    <rangefinder name="ir01_r7" site="ir01_r7" cutoff="0.4"/>
    <rangefinder name="ir01_r8" site="ir01_r8" cutoff="0.4"/>
    <rangefinder name="ir02_r1" site="ir02_r1" cutoff="0.4"/>
    <rangefinder name="ir02_r2" site="ir02_r2" cutoff="0.4"/>
    <rangefinder name="ir02_r3" site="ir02_r3" cutoff="0.4"/>
    <rangefinder name="ir02_r4" site="ir02_r4" cutoff="0.4"/>
    <rangefinder name="ir02_r5" site="ir02_r5" cutoff="0.4"/>
    <rangefinder name="ir02_r6" site="ir02_r6" cutoff="0.4"/>
    <rangefinder name="ir02_r7" site="ir02_r7" cutoff="0.4"/>
    <rangefinder name="ir02_r8" site="ir02_r8" cutoff="0.4"/>
    <rangefinder name="ir03_r1" site="ir03_r1" cutoff="0.4"/>
    <rangefinder name="ir03_r2" site="ir03_r2" cutoff="0.4"/>
    <rangefinder name="ir03_r3" site="ir03_r3" cutoff="0.4"/>
    <rangefinder name="ir03_r4" site="ir03_r4" cutoff="0.4"/>
    <rangefinder name="ir03_r5" site="ir03_r5" cutoff="0.4"/>
    <rangefinder name="ir03_r6" site="ir03_r6" cutoff="0.4"/>
    <rangefinder name="ir03_r7" site="ir03_r7" cutoff="0.4"/>
    <rangefinder name="ir03_r8" site="ir03_r8" cutoff="0.4"/>
    <rangefinder name="ir04_r1" site="ir04_r1" cutoff="0.4"/>
    <rangefinder name="ir04_r2" site="ir04_r2" cutoff="0.4"/>
    <rangefinder name="ir04_r3" site="ir04_r3" cutoff="0.4"/>
    <rangefinder name="ir04_r4" site="ir04_r4" cutoff="0.4"/>
    <rangefinder name="ir04_r5" site="ir04_r5" cutoff="0.4"/>
    <rangefinder name="ir04_r6" site="ir04_r6" cutoff="0.4"/>
    <rangefinder name="ir04_r7" site="ir04_r7" cutoff="0.4"/>
    <rangefinder name="ir04_r8" site="ir04_r8" cutoff="0.4"/>
    <rangefinder name="ir05_r1" site="ir05_r1" cutoff="0.4"/>
    <rangefinder name="ir05_r2" site="ir05_r2" cutoff="0.4"/>
    <rangefinder name="ir05_r3" site="ir05_r3" cutoff="0.4"/>
    <rangefinder name="ir05_r4" site="ir05_r4" cutoff="0.4"/>
    <rangefinder name="ir05_r5" site="ir05_r5" cutoff="0.4"/>
    <rangefinder name="ir05_r6" site="ir05_r6" cutoff="0.4"/>
    <rangefinder name="ir05_r7" site="ir05_r7" cutoff="0.4"/>
    <rangefinder name="ir05_r8" site="ir05_r8" cutoff="0.4"/>
    <rangefinder name="ir06_r1" site="ir06_r1" cutoff="0.4"/>
    <rangefinder name="ir06_r2" site="ir06_r2" cutoff="0.4"/>
    <rangefinder name="ir06_r3" site="ir06_r3" cutoff="0.4"/>
    <rangefinder name="ir06_r4" site="ir06_r4" cutoff="0.4"/>
    <rangefinder name="ir06_r5" site="ir06_r5" cutoff="0.4"/>
    <rangefinder name="ir06_r6" site="ir06_r6" cutoff="0.4"/>
    <rangefinder name="ir06_r7" site="ir06_r7" cutoff="0.4"/>
    <rangefinder name="ir06_r8" site="ir06_r8" cutoff="0.4"/>
    <rangefinder name="ir07_r1" site="ir07_r1" cutoff="0.4"/>
    <rangefinder name="ir07_r2" site="ir07_r2" cutoff="0.4"/>
    <rangefinder name="ir07_r3" site="ir07_r3" cutoff="0.4"/>
    <rangefinder name="ir07_r4" site="ir07_r4" cutoff="0.4"/>
    <rangefinder name="ir07_r5" site="ir07_r5" cutoff="0.4"/>
    <rangefinder name="ir07_r6" site="ir07_r6" cutoff="0.4"/>
    <rangefinder name="ir07_r7" site="ir07_r7" cutoff="0.4"/>
    <rangefinder name="ir07_r8" site="ir07_r8" cutoff="0.4"/>
    <rangefinder name="ir08_r1" site="ir08_r1" cutoff="0.4"/>
    <rangefinder name="ir08_r2" site="ir08_r2" cutoff="0.4"/>
    <rangefinder name="ir08_r3" site="ir08_r3" cutoff="0.4"/>
    <rangefinder name="ir08_r4" site="ir08_r4" cutoff="0.4"/>
    <rangefinder name="ir08_r5" site="ir08_r5" cutoff="0.4"/>
    <rangefinder name="ir08_r6" site="ir08_r6" cutoff="0.4"/>
    <rangefinder name="ir08_r7" site="ir08_r7" cutoff="0.4"/>
    <rangefinder name="ir08_r8" site="ir08_r8" cutoff="0.4"/>
    <rangefinder name="ir09_r1" site="ir09_r1" cutoff="0.4"/>
    <rangefinder name="ir09_r2" site="ir09_r2" cutoff="0.4"/>
    <rangefinder name="ir09_r3" site="ir09_r3" cutoff="0.4"/>
    <rangefinder name="ir09_r4" site="ir09_r4" cutoff="0.4"/>
    <rangefinder name="ir09_r5" site="ir09_r5" cutoff="0.4"/>
    <rangefinder name="ir09_r6" site="ir09_r6" cutoff="0.4"/>
    <rangefinder name="ir09_r7" site="ir09_r7" cutoff="0.4"/>
    <rangefinder name="ir09_r8" site="ir09_r8" cutoff="0.4"/>
    <rangefinder name="ir10_r1" site="ir10_r1" cutoff="0.4"/>
    <rangefinder name="ir10_r2" site="ir10_r2" cutoff="0.4"/>
    <rangefinder name="ir10_r3" site="ir10_r3" cutoff="0.4"/>
    <rangefinder name="ir10_r4" site="ir10_r4" cutoff="0.4"/>
    <rangefinder name="ir10_r5" site="ir10_r5" cutoff="0.4"/>
    <rangefinder name="ir10_r6" site="ir10_r6" cutoff="0.4"/>
    <rangefinder name="ir10_r7" site="ir10_r7" cutoff="0.4"/>
    <rangefinder name="ir10_r8" site="ir10_r8" cutoff="0.4"/>
    <rangefinder name="ir11_r1" site="ir11_r1" cutoff="0.4"/>
    <rangefinder name="ir11_r2" site="ir11_r2" cutoff="0.4"/>
    <rangefinder name="ir11_r3" site="ir11_r3" cutoff="0.4"/>
    <rangefinder name="ir11_r4" site="ir11_r4" cutoff="0.4"/>
    <rangefinder name="ir11_r5" site="ir11_r5" cutoff="0.4"/>
    <rangefinder name="ir11_r6" site="ir11_r6" cutoff="0.4"/>
    <rangefinder name="ir11_r7" site="ir11_r7" cutoff="0.4"/>
    <rangefinder name="ir11_r8" site="ir11_r8" cutoff="0.4"/>
    <rangefinder name="ir12_r1" site="ir12_r1" cutoff="0.4"/>
    <rangefinder name="ir12_r2" site="ir12_r2" cutoff="0.4"/>
    <rangefinder name="ir12_r3" site="ir12_r3" cutoff="0.4"/>
    <rangefinder name="ir12_r4" site="ir12_r4" cutoff="0.4"/>
    <rangefinder name="ir12_r5" site="ir12_r5" cutoff="0.4"/>
    <rangefinder name="ir12_r6" site="ir12_r6" cutoff="0.4"/>
    <rangefinder name="ir12_r7" site="ir12_r7" cutoff="0.4"/>
    <rangefinder name="ir12_r8" site="ir12_r8" cutoff="0.4"/>
    <rangefinder name="ir13_r1" site="ir13_r1" cutoff="0.4"/>
    <rangefinder name="ir13_r2" site="ir13_r2" cutoff="0.4"/>
    <rangefinder name="ir13_r3" site="ir13_r3" cutoff="0.4"/>
    <rangefinder name="ir13_r4" site="ir13_r4" cutoff="0.4"/>
    <rangefinder name="ir13_r5" site="ir13_r5" cutoff="0.4"/>
    <rangefinder name="ir13_r6" site="ir13_r6" cutoff="0.4"/>
    <rangefinder name="ir13_r7" site="ir13_r7" cutoff="0.4"/>
    <rangefinder name="ir13_r8" site="ir13_r8" cutoff="0.4"/>
    <rangefinder name="ir14_r1" site="ir14_r1" cutoff="0.4"/>
    <rangefinder name="ir14_r2" site="ir14_r2" cutoff="0.4"/>
    <rangefinder name="ir14_r3" site="ir14_r3" cutoff="0.4"/>
    <rangefinder name="ir14_r4" site="ir14_r4" cutoff="0.4"/>
    <rangefinder name="ir14_r5" site="ir14_r5" cutoff="0.4"/>
    <rangefinder name="ir14_r6" site="ir14_r6" cutoff="0.4"/>
    <rangefinder name="ir14_r7" site="ir14_r7" cutoff="0.4"/>
    <rangefinder name="ir14_r8" site="ir14_r8" cutoff="0.4"/>
    <rangefinder name="ir15_r1" site="ir15_r1" cutoff="0.4"/>
    <rangefinder name="ir15_r2" site="ir15_r2" cutoff="0.4"/>
    <rangefinder name="ir15_r3" site="ir15_r3" cutoff="0.4"/>
    <rangefinder name="ir15_r4" site="ir15_r4" cutoff="0.4"/>
    <rangefinder name="ir15_r5" site="ir15_r5" cutoff="0.4"/>
    <rangefinder name="ir15_r6" site="ir15_r6" cutoff="0.4"/>
    <rangefinder name="ir15_r7" site="ir15_r7" cutoff="0.4"/>
    <rangefinder name="ir15_r8" site="ir15_r8" cutoff="0.4"/>
    <rangefinder name="ir16_r1" site="ir16_r1" cutoff="0.4"/>
    <rangefinder name="ir16_r2" site="ir16_r2" cutoff="0.4"/>
    <rangefinder name="ir16_r3" site="ir16_r3" cutoff="0.4"/>
    <rangefinder name="ir16_r4" site="ir16_r4" cutoff="0.4"/>
    <rangefinder name="ir16_r5" site="ir16_r5" cutoff="0.4"/>
    <rangefinder name="ir16_r6" site="ir16_r6" cutoff="0.4"/>
    <rangefinder name="ir16_r7" site="ir16_r7" cutoff="0.4"/>
    <rangefinder name="ir16_r8" site="ir16_r8" cutoff="0.4"/>
    <rangefinder name="ir17_r1" site="ir17_r1" cutoff="0.4"/>
    <rangefinder name="ir17_r2" site="ir17_r2" cutoff="0.4"/>
    <rangefinder name="ir17_r3" site="ir17_r3" cutoff="0.4"/>
    <rangefinder name="ir17_r4" site="ir17_r4" cutoff="0.4"/>
    <rangefinder name="ir17_r5" site="ir17_r5" cutoff="0.4"/>
    <rangefinder name="ir17_r6" site="ir17_r6" cutoff="0.4"/>
    <rangefinder name="ir17_r7" site="ir17_r7" cutoff="0.4"/>
    <rangefinder name="ir17_r8" site="ir17_r8" cutoff="0.4"/>
    <rangefinder name="ir18_r1" site="ir18_r1" cutoff="0.4"/>
    <rangefinder name="ir18_r2" site="ir18_r2" cutoff="0.4"/>
    <rangefinder name="ir18_r3" site="ir18_r3" cutoff="0.4"/>
    <rangefinder name="ir18_r4" site="ir18_r4" cutoff="0.4"/>
    <rangefinder name="ir18_r5" site="ir18_r5" cutoff="0.4"/>
    <rangefinder name="ir18_r6" site="ir18_r6" cutoff="0.4"/>
    <rangefinder name="ir18_r7" site="ir18_r7" cutoff="0.4"/>
    <rangefinder name="ir18_r8" site="ir18_r8" cutoff="0.4"/>
    <rangefinder name="ir19_r1" site="ir19_r1" cutoff="0.4"/>
    <rangefinder name="ir19_r2" site="ir19_r2" cutoff="0.4"/>
    <rangefinder name="ir19_r3" site="ir19_r3" cutoff="0.4"/>
    <rangefinder name="ir19_r4" site="ir19_r4" cutoff="0.4"/>
    <rangefinder name="ir19_r5" site="ir19_r5" cutoff="0.4"/>
    <rangefinder name="ir19_r6" site="ir19_r6" cutoff="0.4"/>
    <rangefinder name="ir19_r7" site="ir19_r7" cutoff="0.4"/>
    <rangefinder name="ir19_r8" site="ir19_r8" cutoff="0.4"/>
    <rangefinder name="ir20_r1" site="ir20_r1" cutoff="0.4"/>
    <rangefinder name="ir20_r2" site="ir20_r2" cutoff="0.4"/>
    <rangefinder name="ir20_r3" site="ir20_r3" cutoff="0.4"/>
    <rangefinder name="ir20_r4" site="ir20_r4" cutoff="0.4"/>
    <rangefinder name="ir20_r5" site="ir20_r5" cutoff="0.4"/>
    <rangefinder name="ir20_r6" site="ir20_r6" cutoff="0.4"/>
    <rangefinder name="ir20_r7" site="ir20_r7" cutoff="0.4"/>
    <rangefinder name="ir20_r8" site="ir20_r8" cutoff="0.4"/>
    <rangefinder name="ir21_r1" site="ir21_r1" cutoff="0.4"/>
    <rangefinder name="ir21_r2" site="ir21_r2" cutoff="0.4"/>
    <rangefinder name="ir21_r3" site="ir21_r3" cutoff="0.4"/>
    <rangefinder name="ir21_r4" site="ir21_r4" cutoff="0.4"/>
    <rangefinder name="ir21_r5" site="ir21_r5" cutoff="0.4"/>
    <rangefinder name="ir21_r6" site="ir21_r6" cutoff="0.4"/>
    <rangefinder name="ir21_r7" site="ir21_r7" cutoff="0.4"/>
    <rangefinder name="ir21_r8" site="ir21_r8" cutoff="0.4"/>
    <rangefinder name="ir22_r1" site="ir22_r1" cutoff="0.4"/>
    <rangefinder name="ir22_r2" site="ir22_r2" cutoff="0.4"/>
    <rangefinder name="ir22_r3" site="ir22_r3" cutoff="0.4"/>
    <rangefinder name="ir22_r4" site="ir22_r4" cutoff="0.4"/>
    <rangefinder name="ir22_r5" site="ir22_r5" cutoff="0.4"/>
    <rangefinder name="ir22_r6" site="ir22_r6" cutoff="0.4"/>
    <rangefinder name="ir22_r7" site="ir22_r7" cutoff="0.4"/>
    <rangefinder name="ir22_r8" site="ir22_r8" cutoff="0.4"/>
    <rangefinder name="ir23_r1" site="ir23_r1" cutoff="0.4"/>
    <rangefinder name="ir23_r2" site="ir23_r2" cutoff="0.4"/>
    <rangefinder name="ir23_r3" site="ir23_r3" cutoff="0.4"/>
    <rangefinder name="ir23_r4" site="ir23_r4" cutoff="0.4"/>
    <rangefinder name="ir23_r5" site="ir23_r5" cutoff="0.4"/>
    <rangefinder name="ir23_r6" site="ir23_r6" cutoff="0.4"/>
    <rangefinder name="ir23_r7" site="ir23_r7" cutoff="0.4"/>
    <rangefinder name="ir23_r8" site="ir23_r8" cutoff="0.4"/>
    <rangefinder name="ir24_r1" site="ir24_r1" cutoff="0.4"/>
    <rangefinder name="ir24_r2" site="ir24_r2" cutoff="0.4"/>
    <rangefinder name="ir24_r3" site="ir24_r3" cutoff="0.4"/>
    <rangefinder name="ir24_r4" site="ir24_r4" cutoff="0.4"/>
    <rangefinder name="ir24_r5" site="ir24_r5" cutoff="0.4"/>
    <rangefinder name="ir24_r6" site="ir24_r6" cutoff="0.4"/>
    <rangefinder name="ir24_r7" site="ir24_r7" cutoff="0.4"/>
    <rangefinder name="ir24_r8" site="ir24_r8" cutoff="0.4"/>
    <rangefinder name="ir25_r1" site="ir25_r1" cutoff="0.4"/>
    <rangefinder name="ir25_r2" site="ir25_r2" cutoff="0.4"/>
    <rangefinder name="ir25_r3" site="ir25_r3" cutoff="0.4"/>
    <rangefinder name="ir25_r4" site="ir25_r4" cutoff="0.4"/>
    <rangefinder name="ir25_r5" site="ir25_r5" cutoff="0.4"/>
    <rangefinder name="ir25_r6" site="ir25_r6" cutoff="0.4"/>
    <rangefinder name="ir25_r7" site="ir25_r7" cutoff="0.4"/>
    <rangefinder name="ir25_r8" site="ir25_r8" cutoff="0.4"/>
    <rangefinder name="ir26_r1" site="ir26_r1" cutoff="0.4"/>
    <rangefinder name="ir26_r2" site="ir26_r2" cutoff="0.4"/>
    <rangefinder name="ir26_r3" site="ir26_r3" cutoff="0.4"/>
    <rangefinder name="ir26_r4" site="ir26_r4" cutoff="0.4"/>
    <rangefinder name="ir26_r5" site="ir26_r5" cutoff="0.4"/>
    <rangefinder name="ir26_r6" site="ir26_r6" cutoff="0.4"/>
    <rangefinder name="ir26_r7" site="ir26_r7" cutoff="0.4"/>
    <rangefinder name="ir26_r8" site="ir26_r8" cutoff="0.4"/>
    <rangefinder name="ir27_r1" site="ir27_r1" cutoff="0.4"/>
    <rangefinder name="ir27_r2" site="ir27_r2" cutoff="0.4"/>
    <rangefinder name="ir27_r3" site="ir27_r3" cutoff="0.4"/>
    <rangefinder name="ir27_r4" site="ir27_r4" cutoff="0.4"/>
    <rangefinder name="ir27_r5" site="ir27_r5" cutoff="0.4"/>
    <rangefinder name="ir27_r6" site="ir27_r6" cutoff="0.4"/>
    <rangefinder name="ir27_r7" site="ir27_r7" cutoff="0.4"/>
    <rangefinder name="ir27_r8" site="ir27_r8" cutoff="0.4"/>
    <rangefinder name="ir28_r1" site="ir28_r1" cutoff="0.4"/>
    <rangefinder name="ir28_r2" site="ir28_r2" cutoff="0.4"/>
    <rangefinder name="ir28_r3" site="ir28_r3" cutoff="0.4"/>
    <rangefinder name="ir28_r4" site="ir28_r4" cutoff="0.4"/>
    <rangefinder name="ir28_r5" site="ir28_r5" cutoff="0.4"/>
    <rangefinder name="ir28_r6" site="ir28_r6" cutoff="0.4"/>
    <rangefinder name="ir28_r7" site="ir28_r7" cutoff="0.4"/>
    <rangefinder name="ir28_r8" site="ir28_r8" cutoff="0.4"/>
    <rangefinder name="ir29_r1" site="ir29_r1" cutoff="0.4"/>
    <rangefinder name="ir29_r2" site="ir29_r2" cutoff="0.4"/>
    <rangefinder name="ir29_r3" site="ir29_r3" cutoff="0.4"/>
    <rangefinder name="ir29_r4" site="ir29_r4" cutoff="0.4"/>
    <rangefinder name="ir29_r5" site="ir29_r5" cutoff="0.4"/>
    <rangefinder name="ir29_r6" site="ir29_r6" cutoff="0.4"/>
    <rangefinder name="ir29_r7" site="ir29_r7" cutoff="0.4"/>
    <rangefinder name="ir29_r8" site="ir29_r8" cutoff="0.4"/>
    <rangefinder name="ir30_r1" site="ir30_r1" cutoff="0.4"/>
    <rangefinder name="ir30_r2" site="ir30_r2" cutoff="0.4"/>
    <rangefinder name="ir30_r3" site="ir30_r3" cutoff="0.4"/>
    <rangefinder name="ir30_r4" site="ir30_r4" cutoff="0.4"/>
    <rangefinder name="ir30_r5" site="ir30_r5" cutoff="0.4"/>
    <rangefinder name="ir30_r6" site="ir30_r6" cutoff="0.4"/>
    <rangefinder name="ir30_r7" site="ir30_r7" cutoff="0.4"/>
    <rangefinder name="ir30_r8" site="ir30_r8" cutoff="0.4"/>
    <rangefinder name="ir31_r1" site="ir31_r1" cutoff="0.4"/>
    <rangefinder name="ir31_r2" site="ir31_r2" cutoff="0.4"/>
    <rangefinder name="ir31_r3" site="ir31_r3" cutoff="0.4"/>
    <rangefinder name="ir31_r4" site="ir31_r4" cutoff="0.4"/>
    <rangefinder name="ir31_r5" site="ir31_r5" cutoff="0.4"/>
    <rangefinder name="ir31_r6" site="ir31_r6" cutoff="0.4"/>
    <rangefinder name="ir31_r7" site="ir31_r7" cutoff="0.4"/>
    <rangefinder name="ir31_r8" site="ir31_r8" cutoff="0.4"/>
    <!-- END IR RING SENSORS -->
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
