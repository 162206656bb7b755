<!--
  NimbRo-OP2-class humanoid for capture-step-sim: primitives only, 20 joints in the
  generic chain of the paper's Fig. 4, MX-106 servos as compliant position actuators.
  Every number and its source: capture-step-sim/README.md, "Model assumptions".

  Frames: world z up; the robot faces +x. Every joint is a right-hand rotation about
  +x (roll), +y (pitch) or +z (yaw), on both sides (not mirrored), zero = legs straight
  down, feet flat, arms down: the conventions of capture-step-core/src/joints.rs, so the
  joint map (joints.toml) uses sign +1 and offset 0 throughout.
  Mass: trunk 6.2 + head 0.9 + 2 x arm 1.2 + 2 x leg 4.0 = 17.5 kg.
  Height: sole to hip joint 0.727 m, hip to head top 0.625 m: 1.352 m in the zero pose.
-->
<mujoco model="nimbro-op2-class">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="1024"/>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <!-- Dynamixel MX-106, Protocol 1.0, P gain 32, 12 V, BAM m1 identification
         (servo-model.md section 3): kp = 0.158 P * 8.87 N m, torque clipped at
         0.9625 * 12 V * kt/R, back-EMF and viscous friction as joint damping. -->
    <default class="mx106">
      <joint damping="1.655" armature="0.0266" frictionloss="0.104"/>
      <position kp="44.8" forcerange="-8.54 8.54" inheritrange="1"/>
    </default>
    <!-- A joint driven by two MX-106 in parallel: twice the servo's joint-side
         damping, armature and friction; two position actuators on the joint. -->
    <default class="mx106x2">
      <joint damping="3.31" armature="0.0532" frictionloss="0.208"/>
    </default>
    <default class="body">
      <geom contype="2" conaffinity="0" rgba="0.25 0.3 0.35 1"/>
    </default>
    <default class="foot">
      <!-- Rubber sole on carpet/artificial turf. -->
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
    <body name="trunk" pos="0 0 0.72718">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0.6 -2.6 0.35" xyaxes="0.974 0.225 0 -0.05 0.22 0.974"/>
      <geom name="pelvis" class="body" type="box" size="0.05 0.09 0.03" pos="0 0 0.03" mass="0.6"/>
      <geom name="torso" class="body" type="box" size="0.07 0.11 0.15" pos="0 0 0.20" mass="5.6" rgba="0.8 0.45 0.1 1"/>
      <site name="imu" pos="0 0 0.20" size="0.01"/>

      <body name="left_hip_yaw_link" pos="0 0.08 0">
        <joint name="left_hip_yaw" class="mx106" axis="0 0 1" range="-1.05 1.05"/>
        <geom name="left_hip_yaw_servo" class="body" type="box" size="0.03 0.03 0.02" pos="0 0 0.03" mass="0.25"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll" class="mx106x2" axis="1 0 0" range="-0.85 0.85"/>
          <geom name="left_hip_roll_block" class="body" type="box" size="0.04 0.035 0.035" mass="0.6"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" class="mx106x2" axis="0 1 0" range="-1.85 1.05"/>
            <geom name="left_thigh" class="body" type="box" size="0.04 0.045 0.168" pos="0 0 -0.16779" mass="1.3"/>
            <body name="left_shank" pos="0 0 -0.33559">
              <joint name="left_knee" class="mx106x2" axis="0 1 0" range="-0.05 2.45"/>
              <geom name="left_shank" class="body" type="box" size="0.035 0.04 0.168" pos="0 0 -0.16779" mass="1.0"/>
              <body name="left_ankle_link" pos="0 0 -0.33559">
                <joint name="left_ankle_pitch" class="mx106x2" axis="0 1 0" range="-1.65 1.25"/>
                <geom name="left_ankle_block" class="body" type="box" size="0.03 0.03 0.03" mass="0.3"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" class="mx106x2" axis="1 0 0" range="-0.85 0.85"/>
                  <geom name="left_sole" class="foot" type="box" size="0.15 0.085 0.0125" pos="0.02 0 -0.0425" mass="0.55"/>
                  <site name="left_sole_centre" pos="0 0 -0.055" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_yaw_link" pos="0 -0.08 0">
        <joint name="right_hip_yaw" class="mx106" axis="0 0 1" range="-1.05 1.05"/>
        <geom name="right_hip_yaw_servo" class="body" type="box" size="0.03 0.03 0.02" pos="0 0 0.03" mass="0.25"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll" class="mx106x2" axis="1 0 0" range="-0.85 0.85"/>
          <geom name="right_hip_roll_block" class="body" type="box" size="0.04 0.035 0.035" mass="0.6"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" class="mx106x2" axis="0 1 0" range="-1.85 1.05"/>
            <geom name="right_thigh" class="body" type="box" size="0.04 0.045 0.168" pos="0 0 -0.16779" mass="1.3"/>
            <body name="right_shank" pos="0 0 -0.33559">
              <joint name="right_knee" class="mx106x2" axis="0 1 0" range="-0.05 2.45"/>
              <geom name="right_shank" class="body" type="box" size="0.035 0.04 0.168" pos="0 0 -0.16779" mass="1.0"/>
              <body name="right_ankle_link" pos="0 0 -0.33559">
                <joint name="right_ankle_pitch" class="mx106x2" axis="0 1 0" range="-1.65 1.25"/>
                <geom name="right_ankle_block" class="body" type="box" size="0.03 0.03 0.03" mass="0.3"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" class="mx106x2" axis="1 0 0" range="-0.85 0.85"/>
                  <geom name="right_sole" class="foot" type="box" size="0.15 0.085 0.0125" pos="0.02 0 -0.0425" mass="0.55"/>
                  <site name="right_sole_centre" pos="0 0 -0.055" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="left_shoulder_link" pos="0 0.20625 0.30">
        <joint name="left_shoulder_pitch" class="mx106" axis="0 1 0" range="-2.55 2.55"/>
        <geom name="left_shoulder_servo" class="body" type="sphere" size="0.035" mass="0.25"/>
        <body name="left_upper_arm">
          <joint name="left_shoulder_roll" class="mx106" axis="1 0 0" range="-1.55 1.55"/>
          <geom name="left_upper_arm" class="body" type="capsule" size="0.03" fromto="0 0 0 0 0 -0.26391" mass="0.55"/>
          <body name="left_forearm" pos="0 0 -0.26391">
            <joint name="left_elbow" class="mx106" axis="0 1 0" range="-2.55 0.35"/>
            <geom name="left_forearm" class="body" type="capsule" size="0.025" fromto="0 0 0 0 0 -0.26391" mass="0.4"/>
          </body>
        </body>
      </body>

      <body name="right_shoulder_link" pos="0 -0.20625 0.30">
        <joint name="right_shoulder_pitch" class="mx106" axis="0 1 0" range="-2.55 2.55"/>
        <geom name="right_shoulder_servo" class="body" type="sphere" size="0.035" mass="0.25"/>
        <body name="right_upper_arm">
          <joint name="right_shoulder_roll" class="mx106" axis="1 0 0" range="-1.55 1.55"/>
          <geom name="right_upper_arm" class="body" type="capsule" size="0.03" fromto="0 0 0 0 0 -0.26391" mass="0.55"/>
          <body name="right_forearm" pos="0 0 -0.26391">
            <joint name="right_elbow" class="mx106" axis="0 1 0" range="-2.55 0.35"/>
            <geom name="right_forearm" class="body" type="capsule" size="0.025" fromto="0 0 0 0 0 -0.26391" mass="0.4"/>
          </body>
        </body>
      </body>
      <body name="head_yaw_link" pos="0 0 0.35">
        <joint name="head_yaw" class="mx106" axis="0 0 1" range="-1.55 1.55"/>
        <geom name="neck_servo" class="body" type="cylinder" size="0.03 0.03" pos="0 0 0.03" mass="0.25"/>
        <body name="head" pos="0 0 0.06">
          <joint name="head_pitch" class="mx106" axis="0 1 0" range="-0.65 1.05"/>
          <geom name="head" class="body" type="sphere" size="0.09" pos="0.01 0 0.125" mass="0.65" rgba="0.8 0.45 0.1 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="left_hip_yaw" class="mx106" joint="left_hip_yaw"/>
    <position name="left_hip_roll_a" class="mx106" joint="left_hip_roll"/>
    <position name="left_hip_roll_b" class="mx106" joint="left_hip_roll"/>
    <position name="left_hip_pitch_a" class="mx106" joint="left_hip_pitch"/>
    <position name="left_hip_pitch_b" class="mx106" joint="left_hip_pitch"/>
    <position name="left_knee_a" class="mx106" joint="left_knee"/>
    <position name="left_knee_b" class="mx106" joint="left_knee"/>
    <position name="left_ankle_pitch_a" class="mx106" joint="left_ankle_pitch"/>
    <position name="left_ankle_pitch_b" class="mx106" joint="left_ankle_pitch"/>
    <position name="left_ankle_roll_a" class="mx106" joint="left_ankle_roll"/>
    <position name="left_ankle_roll_b" class="mx106" joint="left_ankle_roll"/>
    <position name="right_hip_yaw" class="mx106" joint="right_hip_yaw"/>
    <position name="right_hip_roll_a" class="mx106" joint="right_hip_roll"/>
    <position name="right_hip_roll_b" class="mx106" joint="right_hip_roll"/>
    <position name="right_hip_pitch_a" class="mx106" joint="right_hip_pitch"/>
    <position name="right_hip_pitch_b" class="mx106" joint="right_hip_pitch"/>
    <position name="right_knee_a" class="mx106" joint="right_knee"/>
    <position name="right_knee_b" class="mx106" joint="right_knee"/>
    <position name="right_ankle_pitch_a" class="mx106" joint="right_ankle_pitch"/>
    <position name="right_ankle_pitch_b" class="mx106" joint="right_ankle_pitch"/>
    <position name="right_ankle_roll_a" class="mx106" joint="right_ankle_roll"/>
    <position name="right_ankle_roll_b" class="mx106" joint="right_ankle_roll"/>
    <position name="left_shoulder_pitch" class="mx106" joint="left_shoulder_pitch"/>
    <position name="left_shoulder_roll" class="mx106" joint="left_shoulder_roll"/>
    <position name="left_elbow" class="mx106" joint="left_elbow"/>
    <position name="right_shoulder_pitch" class="mx106" joint="right_shoulder_pitch"/>
    <position name="right_shoulder_roll" class="mx106" joint="right_shoulder_roll"/>
    <position name="right_elbow" class="mx106" joint="right_elbow"/>
    <position name="head_yaw" class="mx106" joint="head_yaw"/>
    <position name="head_pitch" class="mx106" joint="head_pitch"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
  </sensor>
</mujoco>
