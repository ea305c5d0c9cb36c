<!--
  Two-motor unbalanced semicircular-disc bench (tilting-table analogue), plant only.
  See models/README.md for the parameter table and the source of every value.

  Kinematics: one horizontal axis along +x. Gravity along -z.
    rotor1 (hinge "theta1", world -> rotor 1): absolute angle of motor 1, read by the encoder.
    rotor2 (hinge "coupling", rotor 1 -> rotor 2): twist of the compliant coupling.
  Motor 2's stator is fixed to the world, so its torque acts on the absolute angle
  theta2 = theta1 + coupling: it drives the fixed tendon "theta2" (coefficients 1, 1), which
  also carries bearing 2's damping and Coulomb friction.
  theta = 0 when both disc centres of mass hang straight down; gravity then gives the
  restoring torque +U sin(theta) on the left-hand side of eq. 2.

  Defaults below reproduce paper Table 2 (J = 20e-4 kg m^2, D = 10e-3 N m s/rad,
  U = 10e-2 N m), split equally between the two sides. marc.plant.BenchPlant rewrites the
  inertials, damping, friction and coupling from the scenario through mujoco.MjSpec.
-->
<mujoco model="marc_bench">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <!-- timestep = Tu / substeps = 0.4 ms / 4. implicitfast integrates the bearing and coupling
       damping implicitly; coupling stiffness is explicit: omega_n * dt = 1265 * 1e-4 = 0.13 < 2.
       noslip_iterations removes the creep of frictionloss under a static (gravity) load. -->
  <option timestep="1e-4" gravity="0 0 -9.81" integrator="implicitfast" noslip_iterations="3">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="bench">
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="bearing">
        <!-- D/2 = 5e-3 N m s/rad and Coulomb/2 = 5e-3 N m per bearing.
             solreffriction is clamped by MuJoCo to 2 * timestep; asking for it makes it as
             hard as this timestep allows. -->
        <joint type="hinge" axis="1 0 0" damping="5e-3" frictionloss="5e-3" solreffriction="2e-4 1"/>
      </default>
      <default class="motor">
        <!-- Paper section 5.1: peak torque 15.27 N m per motor (rated 5.09 N m). -->
        <motor ctrlrange="-15.27 15.27" gear="1"/>
      </default>
    </default>
  </default>

  <asset>
    <!-- Semicircular disc, radius R = 0.05 m, thickness 0.01 m, flat edge on the axis and the
         half hanging down (-z) at theta = 0. The compiler takes the convex hull of these
         vertices: 17 points per face on the arc phi = 0..pi, y = R cos phi, z = -R sin phi. -->
    <mesh name="half_disc" vertex="
      -0.005  0.0500000000  0.0000000000   0.005  0.0500000000  0.0000000000
      -0.005  0.0490392640 -0.0097545161   0.005  0.0490392640 -0.0097545161
      -0.005  0.0461939766 -0.0191341716   0.005  0.0461939766 -0.0191341716
      -0.005  0.0415734806 -0.0277785117   0.005  0.0415734806 -0.0277785117
      -0.005  0.0353553391 -0.0353553391   0.005  0.0353553391 -0.0353553391
      -0.005  0.0277785117 -0.0415734806   0.005  0.0277785117 -0.0415734806
      -0.005  0.0191341716 -0.0461939766   0.005  0.0191341716 -0.0461939766
      -0.005  0.0097545161 -0.0490392640   0.005  0.0097545161 -0.0490392640
      -0.005  0.0000000000 -0.0500000000   0.005  0.0000000000 -0.0500000000
      -0.005 -0.0097545161 -0.0490392640   0.005 -0.0097545161 -0.0490392640
      -0.005 -0.0191341716 -0.0461939766   0.005 -0.0191341716 -0.0461939766
      -0.005 -0.0277785117 -0.0415734806   0.005 -0.0277785117 -0.0415734806
      -0.005 -0.0353553391 -0.0353553391   0.005 -0.0353553391 -0.0353553391
      -0.005 -0.0415734806 -0.0277785117   0.005 -0.0415734806 -0.0277785117
      -0.005 -0.0461939766 -0.0191341716   0.005 -0.0461939766 -0.0191341716
      -0.005 -0.0490392640 -0.0097545161   0.005 -0.0490392640 -0.0097545161
      -0.005 -0.0500000000  0.0000000000   0.005 -0.0500000000  0.0000000000"/>
    <material name="disc" rgba="0.80 0.45 0.10 1"/>
    <material name="rotor" rgba="0.55 0.57 0.60 1"/>
    <material name="stator" rgba="0.20 0.22 0.25 1"/>
    <material name="coupling" rgba="0.15 0.45 0.75 1"/>
  </asset>

  <worldbody>
    <body name="base" pos="0 0 0.15" childclass="bench">
      <!-- Motor housings (stators), visual only. -->
      <geom name="stator1" class="visual" type="box" size="0.03 0.04 0.04" pos="-0.16 0 0" material="stator"/>
      <geom name="stator2" class="visual" type="box" size="0.03 0.04 0.04" pos="0.16 0 0" material="stator"/>
      <geom name="pedestal1" class="visual" type="box" size="0.03 0.03 0.075" pos="-0.16 0 -0.075" material="stator"/>
      <geom name="pedestal2" class="visual" type="box" size="0.03 0.03 0.075" pos="0.16 0 -0.075" material="stator"/>

      <body name="rotor1">
        <joint name="theta1" class="bearing"/>
        <!-- Motor 1 rotor and shaft, COM on the axis; 7e-4 = J/2 - disc axis inertia
             (10e-4 - 3.0023e-4); the two other moments only need to be physical. -->
        <inertial pos="-0.08 0 0" mass="1.0" diaginertia="6.99771344267e-4 6.99771344267e-4 6.99771344267e-4"/>
        <geom name="shaft1" class="visual" type="cylinder" size="0.008 0.07" pos="-0.08 0 0" zaxis="1 0 0" material="rotor"/>
        <geom name="hub1" class="visual" type="cylinder" size="0.015 0.01" pos="-0.015 0 0" zaxis="1 0 0" material="coupling"/>
        <body name="disc1" pos="-0.08 0 0">
          <!-- Semicircular disc carrying U/2 = 5e-2 N m: COM at 4R/(3 pi) = 0.0212207 m below
               the axis; m = (U/2) / (g * 4R/(3 pi)) = 0.240183 kg; inertia about the axis
               m R^2 / 2 = 3.0023e-4 kg m^2, i.e. 1.9207e-4 about the COM (parallel axis). -->
          <inertial pos="0 0 -0.0212206590789" mass="0.240182924586"
                    diaginertia="1.92070352578e-4 4.39575490835e-5 1.52115852238e-4"/>
          <geom name="disc1" class="visual" mesh="half_disc" material="disc"/>
        </body>

        <body name="rotor2">
          <joint name="coupling" type="hinge" axis="1 0 0" stiffness="800" damping="0.05"/>
          <inertial pos="0.08 0 0" mass="1.0" diaginertia="6.99771344267e-4 6.99771344267e-4 6.99771344267e-4"/>
          <geom name="shaft2" class="visual" type="cylinder" size="0.008 0.07" pos="0.08 0 0" zaxis="1 0 0" material="rotor"/>
          <geom name="hub2" class="visual" type="cylinder" size="0.015 0.01" pos="0.015 0 0" zaxis="1 0 0" material="coupling"/>
          <body name="disc2" pos="0.08 0 0">
            <inertial pos="0 0 -0.0212206590789" mass="0.240182924586"
                      diaginertia="1.92070352578e-4 4.39575490835e-5 1.52115852238e-4"/>
            <geom name="disc2" class="visual" mesh="half_disc" material="disc"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Absolute angle of motor 2: theta2 = theta1 + coupling. Bearing 2 lives here. -->
    <fixed name="theta2" damping="5e-3" frictionloss="5e-3" solreffriction="2e-4 1">
      <joint joint="theta1" coef="1"/>
      <joint joint="coupling" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- Each motor receives half of the commanded total torque (same current command, 5.1). -->
    <motor name="motor1" class="motor" joint="theta1"/>
    <motor name="motor2" class="motor" tendon="theta2"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0"/>
  </keyframe>
</mujoco>
