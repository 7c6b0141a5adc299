<!--
  wiregrasp off-line arm: a 5-DoF arm (base yaw, shoulder/elbow/wrist pitch, wrist roll) with a
  line gripper (two grooved rollers + a hinged pinch-roller clamp) and a hand-eye camera.
  Every number is explained in README.md beside this file.

  Gripper frame (body "gripper"): origin at the bottom of the palm on the wrist-roll axis,
  +z = approach direction, +x = direction of a wire seated in the groove, +y = z cross x.
  The seated wire axis passes through site "groove_center" at (0, 0, 0.12) along +x.
-->
<mujoco model="wiregrasp_arm">
  <compiler angle="radian"/>

  <default>
    <joint limited="true"/>
    <site group="4" rgba="1 0.2 0.2 1" size="0.003"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
    <default class="collision">
      <geom group="3" density="0" rgba="0.6 0.3 0.3 0.5" friction="0.8 0.02 0.001"/>
    </default>
  </default>

  <custom>
    <!-- joint velocity limits [rad/s]; the single source read by controller/arm.py -->
    <numeric name="velocity_limit_base_yaw" data="1.5"/>
    <numeric name="velocity_limit_shoulder_pitch" data="1.5"/>
    <numeric name="velocity_limit_elbow_pitch" data="2.0"/>
    <numeric name="velocity_limit_wrist_pitch" data="2.5"/>
    <numeric name="velocity_limit_wrist_roll" data="3.0"/>
    <numeric name="velocity_limit_clamp" data="2.0"/>
    <!-- The clamp is closed on the wire from this angle on (rad): its stop on a seated 16 mm
         wire is pi/2 (the pinch roller on the wire's top; the contact's give lets it reach
         1.58 to 1.59), and a wire sitting 1 mm high in the groove stops it some 0.02 rad
         short. Read by the env (the grasp's success) and the controller (CLOSE to VERIFY). -->
    <numeric name="clamp_closed_rad" data="1.56"/>
  </custom>

  <worldbody>
    <body name="arm_base" pos="0 0 0">
      <inertial pos="0 0 0.035" mass="1.2" diaginertia="0.00176 0.00176 0.00254"/>
      <geom name="base_plate_visual" class="visual" type="cylinder" size="0.07 0.02" pos="0 0 0.02"
            rgba="0.25 0.25 0.28 1"/>
      <geom name="base_motor_visual" class="visual" type="cylinder" size="0.05 0.02" pos="0 0 0.06"
            rgba="0.7 0.7 0.72 1"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.07 0.04" pos="0 0 0.04"/>

      <body name="turret" pos="0 0 0.04">
        <inertial pos="0 0 0.035" mass="0.8" diaginertia="0.00098 0.00072 0.00098"/>
        <joint name="base_yaw" type="hinge" axis="0 0 1" range="-3.05 3.05" armature="0.1"
               damping="1.0"/>
        <geom name="turret_visual" class="visual" type="cylinder" size="0.045 0.05" pos="0 0 0.04"
              quat="0.70710678 0.70710678 0 0" rgba="0.7 0.7 0.72 1"/>
        <geom name="turret_collision" class="collision" type="cylinder" size="0.045 0.05"
              pos="0 0 0.04" quat="0.70710678 0.70710678 0 0"/>

        <body name="upper_arm" pos="0 0 0.04">
          <inertial pos="0 0 0.13" mass="0.9" diaginertia="0.00527 0.00527 0.000405"/>
          <joint name="shoulder_pitch" type="hinge" axis="0 1 0" range="-1.75 1.75" armature="0.1"
                 damping="1.0"/>
          <geom name="upper_arm_visual" class="visual" type="capsule" size="0.03"
                fromto="0 0 0.05 0 0 0.23" rgba="0.8 0.8 0.82 1"/>
          <geom name="elbow_motor_visual" class="visual" type="cylinder" size="0.035 0.04"
                pos="0 0 0.26" quat="0.70710678 0.70710678 0 0" rgba="0.25 0.25 0.28 1"/>
          <geom name="upper_arm_collision" class="collision" type="capsule" size="0.03"
                fromto="0 0 0.05 0 0 0.23"/>

          <body name="forearm" pos="0 0 0.26">
            <inertial pos="0 0 0.11" mass="0.6" diaginertia="0.00297 0.00297 0.000188"/>
            <joint name="elbow_pitch" type="hinge" axis="0 1 0" range="-2.5 2.5" armature="0.06"
                   damping="0.5"/>
            <geom name="forearm_visual" class="visual" type="capsule" size="0.025"
                  fromto="0 0 0.05 0 0 0.21" rgba="0.8 0.8 0.82 1"/>
            <geom name="forearm_collision" class="collision" type="capsule" size="0.025"
                  fromto="0 0 0.05 0 0 0.21"/>

            <body name="wrist_link" pos="0 0 0.24">
              <inertial pos="0 0 0.02" mass="0.35" diaginertia="0.000248 0.00021 0.000248"/>
              <joint name="wrist_pitch" type="hinge" axis="0 1 0" range="-2.0 2.0" armature="0.03"
                     damping="0.2"/>
              <geom name="wrist_motor_visual" class="visual" type="cylinder" size="0.03 0.035"
                    quat="0.70710678 0.70710678 0 0" rgba="0.25 0.25 0.28 1"/>
              <geom name="wrist_roll_motor_visual" class="visual" type="cylinder" size="0.025 0.01"
                    pos="0 0 0.04" rgba="0.7 0.7 0.72 1"/>
              <geom name="wrist_collision" class="collision" type="cylinder" size="0.03 0.035"
                    quat="0.70710678 0.70710678 0 0"/>

              <body name="gripper" pos="0 0 0.05">
                <inertial pos="0 0.005 0.05" mass="0.45" diaginertia="0.000915 0.0015 0.001335"/>
                <joint name="wrist_roll" type="hinge" axis="0 0 1" range="-3.05 3.05"
                       armature="0.02" damping="0.1"/>

                <!-- palm plate: top face at z = 0.015 -->
                <geom name="palm_visual" class="visual" type="box" size="0.08 0.06 0.0075"
                      pos="0 0 0.0075" rgba="0.25 0.25 0.28 1"/>
                <geom name="palm_collision" class="collision" type="box" size="0.08 0.06 0.0075"
                      pos="0 0 0.0075"/>
                <geom name="camera_housing_visual" class="visual" type="box"
                      size="0.012 0.012 0.0025" pos="0 0 0.0175" rgba="0.05 0.05 0.05 1"/>

                <!-- grooved jaw: two grooved rollers (axes along y) at x = +-0.06, centre
                     z = 0.094; groove bottom radius 0.018 touches a seated 16 mm wire, flanges
                     (radius 0.026) on both sides form a U groove 18 mm wide, and two 45 deg
                     guide plates per roller open it into a V funnel above the flanges. -->
                <geom name="groove_jaw_front_bottom" class="collision" type="cylinder"
                      size="0.018 0.009" pos="0.06 0 0.094" quat="0.70710678 0.70710678 0 0"/>
                <geom name="groove_jaw_front_flange_l" class="collision" type="cylinder"
                      size="0.026 0.004" pos="0.06 -0.013 0.094" quat="0.70710678 0.70710678 0 0"/>
                <geom name="groove_jaw_front_flange_r" class="collision" type="cylinder"
                      size="0.026 0.004" pos="0.06 0.013 0.094" quat="0.70710678 0.70710678 0 0"/>
                <geom name="groove_jaw_front_guide_l" class="collision" type="box"
                      size="0.008 0.002 0.014" pos="0.06 -0.022 0.128"
                      quat="0.92387953 0.38268343 0 0"/>
                <geom name="groove_jaw_front_guide_r" class="collision" type="box"
                      size="0.008 0.002 0.014" pos="0.06 0.022 0.128"
                      quat="0.92387953 -0.38268343 0 0"/>
                <geom name="groove_jaw_back_bottom" class="collision" type="cylinder"
                      size="0.018 0.009" pos="-0.06 0 0.094" quat="0.70710678 0.70710678 0 0"/>
                <geom name="groove_jaw_back_flange_l" class="collision" type="cylinder"
                      size="0.026 0.004" pos="-0.06 -0.013 0.094" quat="0.70710678 0.70710678 0 0"/>
                <geom name="groove_jaw_back_flange_r" class="collision" type="cylinder"
                      size="0.026 0.004" pos="-0.06 0.013 0.094" quat="0.70710678 0.70710678 0 0"/>
                <geom name="groove_jaw_back_guide_l" class="collision" type="box"
                      size="0.008 0.002 0.014" pos="-0.06 -0.022 0.128"
                      quat="0.92387953 0.38268343 0 0"/>
                <geom name="groove_jaw_back_guide_r" class="collision" type="box"
                      size="0.008 0.002 0.014" pos="-0.06 0.022 0.128"
                      quat="0.92387953 -0.38268343 0 0"/>
                <!-- the same shapes, drawn -->
                <geom name="groove_jaw_front_bottom_visual" class="visual" type="cylinder"
                      size="0.018 0.009" pos="0.06 0 0.094" quat="0.70710678 0.70710678 0 0"
                      rgba="0.15 0.15 0.15 1"/>
                <geom name="groove_jaw_front_flanges_visual" class="visual" type="cylinder"
                      size="0.026 0.017" pos="0.06 0 0.094" quat="0.70710678 0.70710678 0 0"
                      rgba="0.85 0.45 0.1 0.6"/>
                <geom name="groove_jaw_back_bottom_visual" class="visual" type="cylinder"
                      size="0.018 0.009" pos="-0.06 0 0.094" quat="0.70710678 0.70710678 0 0"
                      rgba="0.15 0.15 0.15 1"/>
                <geom name="groove_jaw_back_flanges_visual" class="visual" type="cylinder"
                      size="0.026 0.017" pos="-0.06 0 0.094" quat="0.70710678 0.70710678 0 0"
                      rgba="0.85 0.45 0.1 0.6"/>
                <geom name="groove_guides_front_l_visual" class="visual" type="box"
                      size="0.008 0.002 0.014" pos="0.06 -0.022 0.128"
                      quat="0.92387953 0.38268343 0 0" rgba="0.85 0.45 0.1 1"/>
                <geom name="groove_guides_front_r_visual" class="visual" type="box"
                      size="0.008 0.002 0.014" pos="0.06 0.022 0.128"
                      quat="0.92387953 -0.38268343 0 0" rgba="0.85 0.45 0.1 1"/>
                <geom name="groove_guides_back_l_visual" class="visual" type="box"
                      size="0.008 0.002 0.014" pos="-0.06 -0.022 0.128"
                      quat="0.92387953 0.38268343 0 0" rgba="0.85 0.45 0.1 1"/>
                <geom name="groove_guides_back_r_visual" class="visual" type="box"
                      size="0.008 0.002 0.014" pos="-0.06 0.022 0.128"
                      quat="0.92387953 -0.38268343 0 0" rgba="0.85 0.45 0.1 1"/>
                <!-- side plates carrying the roller axles -->
                <geom name="roller_plate_front_l" class="collision" type="box"
                      size="0.01 0.002 0.0395" pos="0.06 -0.02 0.0545"/>
                <geom name="roller_plate_front_r" class="collision" type="box"
                      size="0.01 0.002 0.0395" pos="0.06 0.02 0.0545"/>
                <geom name="roller_plate_back_l" class="collision" type="box"
                      size="0.01 0.002 0.0395" pos="-0.06 -0.02 0.0545"/>
                <geom name="roller_plate_back_r" class="collision" type="box"
                      size="0.01 0.002 0.0395" pos="-0.06 0.02 0.0545"/>
                <geom name="roller_plates_front_visual" class="visual" type="box"
                      size="0.01 0.022 0.0395" pos="0.06 0 0.0545" rgba="0.7 0.7 0.72 0.4"/>
                <geom name="roller_plates_back_visual" class="visual" type="box"
                      size="0.01 0.022 0.0395" pos="-0.06 0 0.0545" rgba="0.7 0.7 0.72 0.4"/>
                <!-- post carrying the clamp hinge at (0, 0.045, 0.14) -->
                <geom name="clamp_post_collision" class="collision" type="box"
                      size="0.008 0.006 0.0625" pos="0 0.045 0.0775"/>
                <geom name="clamp_post_visual" class="visual" type="box" size="0.008 0.006 0.0625"
                      pos="0 0.045 0.0775" rgba="0.7 0.7 0.72 1"/>

                <site name="groove_center" pos="0 0 0.12"/>
                <camera name="hand_eye" pos="0 0 0.02" xyaxes="0 1 0 1 0 0" fovy="60"
                        resolution="320 240"/>
                <site name="range_site" pos="0 0 0.021"/>
                <!-- rangefinder fan: row r0 at x = +0.03 (image top), r1 at x = -0.03;
                     k = 0..7 from y = -0.06 (image left) to y = +0.06 (image right) -->
                <site name="range_fan_r0_0" pos="0.03 -0.0525 0.022"/>
                <site name="range_fan_r0_1" pos="0.03 -0.0375 0.022"/>
                <site name="range_fan_r0_2" pos="0.03 -0.0225 0.022"/>
                <site name="range_fan_r0_3" pos="0.03 -0.0075 0.022"/>
                <site name="range_fan_r0_4" pos="0.03 0.0075 0.022"/>
                <site name="range_fan_r0_5" pos="0.03 0.0225 0.022"/>
                <site name="range_fan_r0_6" pos="0.03 0.0375 0.022"/>
                <site name="range_fan_r0_7" pos="0.03 0.0525 0.022"/>
                <site name="range_fan_r1_0" pos="-0.03 -0.0525 0.022"/>
                <site name="range_fan_r1_1" pos="-0.03 -0.0375 0.022"/>
                <site name="range_fan_r1_2" pos="-0.03 -0.0225 0.022"/>
                <site name="range_fan_r1_3" pos="-0.03 -0.0075 0.022"/>
                <site name="range_fan_r1_4" pos="-0.03 0.0075 0.022"/>
                <site name="range_fan_r1_5" pos="-0.03 0.0225 0.022"/>
                <site name="range_fan_r1_6" pos="-0.03 0.0375 0.022"/>
                <site name="range_fan_r1_7" pos="-0.03 0.0525 0.022"/>

                <!-- clamp jaw: a lever hinged about x at the top of the post; q = 0 points it
                     up (open), q = pi/2 lays it over the groove so the pinch roller touches
                     the top of a seated 16 mm wire. -->
                <body name="clamp_lever" pos="0 0.045 0.14">
                  <inertial pos="0 0 0.035" mass="0.06" diaginertia="1.45e-5 1.45e-5 4e-6"/>
                  <joint name="clamp" type="hinge" axis="1 0 0" range="0 1.65" armature="0.001"
                         damping="0.05"/>
                  <geom name="clamp_jaw_lever" class="collision" type="box"
                        size="0.006 0.004 0.0175" pos="0 0 0.0175"/>
                  <geom name="clamp_jaw_roller" class="collision" type="cylinder"
                        size="0.012 0.01" pos="0 0 0.045"/>
                  <geom name="clamp_jaw_lever_visual" class="visual" type="box"
                        size="0.006 0.004 0.0175" pos="0 0 0.0175" rgba="0.7 0.7 0.72 1"/>
                  <geom name="clamp_jaw_roller_visual" class="visual" type="cylinder"
                        size="0.012 0.01" pos="0 0 0.045" rgba="0.15 0.15 0.15 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- arm_base is welded to the world, so MuJoCo's parent-child filter does not apply to it -->
    <exclude body1="arm_base" body2="turret"/>
  </contact>

  <actuator>
    <position name="base_yaw" joint="base_yaw" kp="400" kv="40" ctrlrange="-3.05 3.05"
              forcerange="-20 20"/>
    <position name="shoulder_pitch" joint="shoulder_pitch" kp="1000" kv="60"
              ctrlrange="-1.75 1.75" forcerange="-40 40"/>
    <position name="elbow_pitch" joint="elbow_pitch" kp="600" kv="35" ctrlrange="-2.5 2.5"
              forcerange="-25 25"/>
    <position name="wrist_pitch" joint="wrist_pitch" kp="200" kv="10" ctrlrange="-2.0 2.0"
              forcerange="-8 8"/>
    <position name="wrist_roll" joint="wrist_roll" kp="100" kv="5" ctrlrange="-3.05 3.05"
              forcerange="-4 4"/>
    <position name="clamp" joint="clamp" kp="20" kv="0.5" ctrlrange="0 1.65" forcerange="-3 3"/>
  </actuator>

  <sensor>
    <rangefinder name="range" site="range_site"/>
    <rangefinder name="range_fan_r0_0" site="range_fan_r0_0"/>
    <rangefinder name="range_fan_r0_1" site="range_fan_r0_1"/>
    <rangefinder name="range_fan_r0_2" site="range_fan_r0_2"/>
    <rangefinder name="range_fan_r0_3" site="range_fan_r0_3"/>
    <rangefinder name="range_fan_r0_4" site="range_fan_r0_4"/>
    <rangefinder name="range_fan_r0_5" site="range_fan_r0_5"/>
    <rangefinder name="range_fan_r0_6" site="range_fan_r0_6"/>
    <rangefinder name="range_fan_r0_7" site="range_fan_r0_7"/>
    <rangefinder name="range_fan_r1_0" site="range_fan_r1_0"/>
    <rangefinder name="range_fan_r1_1" site="range_fan_r1_1"/>
    <rangefinder name="range_fan_r1_2" site="range_fan_r1_2"/>
    <rangefinder name="range_fan_r1_3" site="range_fan_r1_3"/>
    <rangefinder name="range_fan_r1_4" site="range_fan_r1_4"/>
    <rangefinder name="range_fan_r1_5" site="range_fan_r1_5"/>
    <rangefinder name="range_fan_r1_6" site="range_fan_r1_6"/>
    <rangefinder name="range_fan_r1_7" site="range_fan_r1_7"/>
  </sensor>

  <keyframe>
    <!-- camera looking straight up (approach = world +z), image vertical along world +x -->
    <key name="home" qpos="0 0.6 -1.2 0.6 0 0" ctrl="0 0.6 -1.2 0.6 0 0"/>
  </keyframe>
</mujoco>
