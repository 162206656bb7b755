<!--
  Kid-size humanoid for capture-step-sim (a second, differently proportioned robot for
  the any-robot harness): half the NimbRo-OP2-class leg (thigh = shank = 0.17 m), about
  0.66 m tall and 4.7 kg, ROBOTIS OP3-like, one Dynamixel XM430-W350 per joint.
  Primitives only; same joint chain (the paper's Fig. 4) and the core's conventions
  (roll +x, pitch +y, yaw +z on both sides, zero = straight legs, arms down), so the
  joint map uses sign +1 and offset 0.
  Mass: trunk 1.6 + head 0.35 + 2 x arm 0.25 + 2 x leg 1.11 = 4.67 kg.
  Height: sole to hip joint 0.370 m, hip to head top 0.30 m.
  Every number and its source: capture-step-sim/README.md, "The second robot".
-->
<mujoco model="kid-size">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="1024"/>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <!-- Dynamixel XM430-W350, Protocol 2.0, Position P gain 800 (the factory default),
         12 V (servo-model.md section 2): K = 4.1 N m x 4.60 /rad = 18.9 N m/rad, torque
         clipped at the 4.1 N m stall torque, back-EMF slope 4.1/4.817 = 0.85 N m s/rad
         as joint damping. Armature 0.045 kg m^2 and friction 0.03 N m: the values of
         MuJoCo Menagerie's ROBOTIS OP3 (origin unknown; no identified XM430 values exist,
         servo-model.md section 4). -->
    <default class="xm430">
      <joint damping="0.85" armature="0.045" frictionloss="0.03"/>
      <position kp="18.9" forcerange="-4.1 4.1" inheritrange="1"/>
    </default>
    <default class="body">
      <geom contype="2" conaffinity="0" rgba="0.25 0.3 0.35 1"/>
    </default>
    <default class="foot">
      <geom contype="1" conaffinity="1" friction="0.9 0.02 0.001" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.35 0.45 0.35" rgb2="0.3 0.4 0.3" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0.2 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="3" friction="0.9 0.02 0.001"/>
    <body name="trunk" pos="0 0 0.37000">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0.3 -1.3 0.18" xyaxes="0.974 0.225 0 -0.05 0.22 0.974"/>
      <geom name="pelvis" class="body" type="box" size="0.03 0.05 0.015" pos="0 0 0.015" mass="0.3"/>
      <geom name="torso" class="body" type="box" size="0.04 0.06 0.08" pos="0 0 0.11" mass="1.3" rgba="0.2 0.45 0.8 1"/>
      <site name="imu" pos="0 0 0.11" size="0.006"/>
      <body name="left_hip_yaw_link" pos="0 0.045 0">
        <joint name="left_hip_yaw" class="xm430" axis="0 0 1" range="-1.05 1.05"/>
        <geom name="left_hip_yaw_servo" class="body" type="box" size="0.017 0.014 0.012" pos="0 0 0.018" mass="0.08"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll" class="xm430" axis="1 0 0" range="-0.85 0.85"/>
          <geom name="left_hip_roll_block" class="body" type="box" size="0.022 0.018 0.018" mass="0.2"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" class="xm430" axis="0 1 0" range="-1.85 1.05"/>
            <geom name="left_thigh" class="body" type="box" size="0.022 0.024 0.085" pos="0 0 -0.085" mass="0.35"/>
            <body name="left_shank" pos="0 0 -0.17">
              <joint name="left_knee" class="xm430" axis="0 1 0" range="-0.05 2.45"/>
              <geom name="left_shank" class="body" type="box" size="0.02 0.022 0.085" pos="0 0 -0.085" mass="0.25"/>
              <body name="left_ankle_link" pos="0 0 -0.17">
                <joint name="left_ankle_pitch" class="xm430" axis="0 1 0" range="-1.65 1.25"/>
                <geom name="left_ankle_block" class="body" type="box" size="0.017 0.017 0.014" mass="0.08"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" class="xm430" axis="1 0 0" range="-0.85 0.85"/>
                  <geom name="left_sole" class="foot" type="box" size="0.075 0.045 0.0075" pos="0.01 0 -0.0225" mass="0.15"/>
                  <site name="left_sole_centre" pos="0 0 -0.03" size="0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_hip_yaw_link" pos="0 -0.045 0">
        <joint name="right_hip_yaw" class="xm430" axis="0 0 1" range="-1.05 1.05"/>
        <geom name="right_hip_yaw_servo" class="body" type="box" size="0.017 0.014 0.012" pos="0 0 0.018" mass="0.08"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll" class="xm430" axis="1 0 0" range="-0.85 0.85"/>
          <geom name="right_hip_roll_block" class="body" type="box" size="0.022 0.018 0.018" mass="0.2"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" class="xm430" axis="0 1 0" range="-1.85 1.05"/>
            <geom name="right_thigh" class="body" type="box" size="0.022 0.024 0.085" pos="0 0 -0.085" mass="0.35"/>
            <body name="right_shank" pos="0 0 -0.17">
              <joint name="right_knee" class="xm430" axis="0 1 0" range="-0.05 2.45"/>
              <geom name="right_shank" class="body" type="box" size="0.02 0.022 0.085" pos="0 0 -0.085" mass="0.25"/>
              <body name="right_ankle_link" pos="0 0 -0.17">
                <joint name="right_ankle_pitch" class="xm430" axis="0 1 0" range="-1.65 1.25"/>
                <geom name="right_ankle_block" class="body" type="box" size="0.017 0.017 0.014" mass="0.08"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" class="xm430" axis="1 0 0" range="-0.85 0.85"/>
                  <geom name="right_sole" class="foot" type="box" size="0.075 0.045 0.0075" pos="0.01 0 -0.0225" mass="0.15"/>
                  <site name="right_sole_centre" pos="0 0 -0.03" size="0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="left_shoulder_link" pos="0 0.075 0.17">
        <joint name="left_shoulder_pitch" class="xm430" axis="0 1 0" range="-2.55 2.55"/>
        <geom name="left_shoulder_servo" class="body" type="sphere" size="0.016" mass="0.05"/>
        <body name="left_upper_arm">
          <joint name="left_shoulder_roll" class="xm430" axis="1 0 0" range="-1.55 1.55"/>
          <geom name="left_upper_arm" class="body" type="capsule" size="0.014" fromto="0 0 0 0 0 -0.11" mass="0.11"/>
          <body name="left_forearm" pos="0 0 -0.11">
            <joint name="left_elbow" class="xm430" axis="0 1 0" range="-2.55 0.35"/>
            <geom name="left_forearm" class="body" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.11" mass="0.09"/>
          </body>
        </body>
      </body>
      <body name="right_shoulder_link" pos="0 -0.075 0.17">
        <joint name="right_shoulder_pitch" class="xm430" axis="0 1 0" range="-2.55 2.55"/>
        <geom name="right_shoulder_servo" class="body" type="sphere" size="0.016" mass="0.05"/>
        <body name="right_upper_arm">
          <joint name="right_shoulder_roll" class="xm430" axis="1 0 0" range="-1.55 1.55"/>
          <geom name="right_upper_arm" class="body" type="capsule" size="0.014" fromto="0 0 0 0 0 -0.11" mass="0.11"/>
          <body name="right_forearm" pos="0 0 -0.11">
            <joint name="right_elbow" class="xm430" axis="0 1 0" range="-2.55 0.35"/>
            <geom name="right_forearm" class="body" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.11" mass="0.09"/>
          </body>
        </body>
      </body>
      <body name="head_yaw_link" pos="0 0 0.19">
        <joint name="head_yaw" class="xm430" axis="0 0 1" range="-1.55 1.55"/>
        <geom name="neck_servo" class="body" type="cylinder" size="0.014 0.014" pos="0 0 0.014" mass="0.08"/>
        <body name="head" pos="0 0 0.03">
          <joint name="head_pitch" class="xm430" axis="0 1 0" range="-0.65 1.05"/>
          <geom name="head" class="body" type="sphere" size="0.05" pos="0.005 0 0.06" mass="0.27" rgba="0.2 0.45 0.8 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="left_hip_yaw" class="xm430" joint="left_hip_yaw"/>
    <position name="left_hip_roll" class="xm430" joint="left_hip_roll"/>
    <position name="left_hip_pitch" class="xm430" joint="left_hip_pitch"/>
    <position name="left_knee" class="xm430" joint="left_knee"/>
    <position name="left_ankle_pitch" class="xm430" joint="left_ankle_pitch"/>
    <position name="left_ankle_roll" class="xm430" joint="left_ankle_roll"/>
    <position name="right_hip_yaw" class="xm430" joint="right_hip_yaw"/>
    <position name="right_hip_roll" class="xm430" joint="right_hip_roll"/>
    <position name="right_hip_pitch" class="xm430" joint="right_hip_pitch"/>
    <position name="right_knee" class="xm430" joint="right_knee"/>
    <position name="right_ankle_pitch" class="xm430" joint="right_ankle_pitch"/>
    <position name="right_ankle_roll" class="xm430" joint="right_ankle_roll"/>
    <position name="left_shoulder_pitch" class="xm430" joint="left_shoulder_pitch"/>
    <position name="left_shoulder_roll" class="xm430" joint="left_shoulder_roll"/>
    <position name="left_elbow" class="xm430" joint="left_elbow"/>
    <position name="right_shoulder_pitch" class="xm430" joint="right_shoulder_pitch"/>
    <position name="right_shoulder_roll" class="xm430" joint="right_shoulder_roll"/>
    <position name="right_elbow" class="xm430" joint="right_elbow"/>
    <position name="head_yaw" class="xm430" joint="head_yaw"/>
    <position name="head_pitch" class="xm430" joint="head_pitch"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
  </sensor>
</mujoco>
