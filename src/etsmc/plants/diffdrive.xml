<!--
  A small differential-drive robot for etsmc's MuJoCo plant (etsmc.plants.mujoco, docs/mujoco.md).

  Geometry: wheel radius r = 0.05 m, track width L = 0.30 m (wheel centres at y = +-0.15 m);
  the plant reads both from this file (the wheel geoms' radius, the wheel bodies' y).
  Mass 3.0 kg: chassis box 0.30 x 0.20 x 0.06 m, 2.56 kg, its centre 3 cm behind the axle;
  wheels 0.20 kg each (solid discs 2 cm wide); casters 0.02 kg each. Inertias from the geoms.
  The chassis body's frame sits on the axle midpoint, the point whose pose (x, y, theta) the
  kinematic model (2.1) describes; +x is forward, +y to the left, +z up.

  Support: the two wheels and a rear caster (a frictionless sphere: condim 1 and priority 1, so
  its own contact properties win over the floor's) carry the robot; the system's centre of mass
  is about 2.6 cm behind the axle, so the wheels carry about 79 % of the weight and the caster
  21 %. A front caster 3 mm above the floor stops the robot tipping forward under hard braking.

  Drive: one velocity actuator per wheel, torque kv (omega_set - omega), kv = 1 N m s/rad: with
  the robot's inertia seen at each wheel (about 0.004 kg m^2) a wheel-speed time constant of about
  4 ms, below the 10 ms control period. ctrlrange is the wheel-speed limit, +-150 rad/s (7.5 m/s
  at the rim): Experiment 1 commands v = 5.8 m/s at t = 0, and a lower limit would clip it.
  forcerange is the motor torque limit, +-0.5 N m per wheel (10 N at the rim, 6.7 m/s^2 for the
  robot; below the traction at friction 1.5, about 0.87 N m per wheel, so that full torque does
  not spin the wheels there; without a limit a step of the set-point gives a torque impulse
  whose reaction flips the chassis). The plant's spec may override kv, the
  speed limit and the torque limit.

  Contact: the floor and the wheels have sliding friction 1.5 (the plant's spec may override
  both; MuJoCo takes the larger of two geoms' friction); solref 0.005 s (stiffer than MuJoCo's
  0.02 s default: the wheels sink 0.06 mm instead of 0.6 mm, which would shorten their rolling
  radius by 1 %). Timestep 1 ms, implicitfast integrator (the actuators' velocity feedback is
  integrated implicitly).
-->
<mujoco model="etsmc_diffdrive">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <geom contype="1" conaffinity="1" condim="3" solref="0.005 1"/>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" friction="1.5 0.005 0.0001"/>

    <body name="chassis" pos="0 0 0.05">
      <freejoint name="root"/>
      <geom name="body" type="box" size="0.15 0.10 0.03" pos="-0.03 0 0.01" mass="2.56"/>
      <geom name="caster_rear" type="sphere" size="0.015" pos="-0.12 0 -0.035" mass="0.02"
            condim="1" priority="1" friction="0 0 0"/>
      <geom name="caster_front" type="sphere" size="0.015" pos="0.12 0 -0.032" mass="0.02"
            condim="1" priority="1" friction="0 0 0"/>

      <body name="wheel_left" pos="0 0.15 0">
        <joint name="wheel_left" type="hinge" axis="0 1 0"/>
        <geom name="wheel_left" type="cylinder" size="0.05 0.01" euler="1.5707963267948966 0 0"
              mass="0.2" friction="1.5 0.005 0.0001"/>
      </body>
      <body name="wheel_right" pos="0 -0.15 0">
        <joint name="wheel_right" type="hinge" axis="0 1 0"/>
        <geom name="wheel_right" type="cylinder" size="0.05 0.01" euler="1.5707963267948966 0 0"
              mass="0.2" friction="1.5 0.005 0.0001"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="wheel_left" joint="wheel_left" kv="1.0" ctrllimited="true"
              ctrlrange="-150 150" forcelimited="true" forcerange="-0.5 0.5"/>
    <velocity name="wheel_right" joint="wheel_right" kv="1.0" ctrllimited="true"
              ctrlrange="-150 150" forcelimited="true" forcerange="-0.5 0.5"/>
  </actuator>
</mujoco>
