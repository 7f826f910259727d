<!--
  Bioloid type-A humanoid (18 DOF), sized after the reference paper's robot:
  about 0.40 m tall, 1.77 kg, feet 0.10 m x 0.06 m standing on four corner pads.

  Frame: x forward (the walking direction), y to the robot's left, z up.
  Every hinge is positive by the right-hand rule about its axis:
    pitch joints (axis +y): positive swings a hanging limb backward;
    roll joints (axis +x): positive swings a hanging limb toward +y (left);
    yaw joints (axis +z): positive turns the toe to the left.
  Joints and actuators are named after the Bioloid type-A servo IDs 1..18;
  the actuators are listed in servo-ID order.

  Servos (AX-12A): PD position servos, force = kp (ctrl - q) - kv qdot with
  kp 40 N m/rad and kv 3 N m s/rad, limited to the stall torque 1.5 N m
  (forcerange); the robot crate sets ctrl ahead of the commanded position
  by kv/kp times its rate, so the servo's damping brakes sway but not a
  commanded motion. The joints add the gearbox's (254:1) losses: dry
  friction 0.4 N m and damping 0.5 N m s/rad. Measured in issue 3, over the
  24 actions from three balance postures: one control interval after an
  action the ZMP is within 2.2 mm (mean) of where it settles and the joints
  within 0.27 rad of their goal. With the earlier passive damping of 5 N m s/rad
  the 1.5 N m limit held every joint below 0.3 rad/s, so a posture took
  seconds to follow its goal, unseen by the ZMP state, and balance with
  the payload was not learned.
  The speed limit (59 rpm) is applied by the servo model in the robot crate,
  which moves each actuator's commanded position toward its goal no faster.
  Foot sensors: each corner pad (a small sphere, the only part of the foot
  that collides) sits inside a touch-sensor site of the same name.
  Payload: the `payload` body on the torso's back carries no mass here; the
  robot crate sets its mass (the paper's 200 g item is `payload-kg 0.2`).

  Timestep 8 ms (Euler; MuJoCo's Euler treats joint damping implicitly):
  physics is nearly all of a run's time, and 8 ms halves it against 4 ms
  with the same settled ZMP for every action (calibration within 0.1 mm)
  and the same balance learned (measured in issue 3). The contacts' default
  time constant (20 ms) is still above twice the timestep, as MuJoCo asks.

  Collision: robot geoms (contype 2, conaffinity 0) touch terrain geoms
  (contype 1, conaffinity 2) but never each other.
-->
<mujoco model="bioloid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.008" integrator="Euler"/>

  <default>
    <default class="bioloid">
      <geom contype="2" conaffinity="0" rgba="0.75 0.75 0.78 1" friction="1.0 0.02 0.001"/>
      <joint type="hinge" damping="0.5" armature="0.006" frictionloss="0.4"/>
      <general gaintype="fixed" biastype="affine" gainprm="40" biasprm="0 -40 -3" forcerange="-1.5 1.5"/>
      <site rgba="1 0.2 0.2 0.4"/>
      <default class="frame">
        <geom rgba="0.25 0.25 0.28 1"/>
      </default>
      <default class="sole">
        <geom type="box" size="0.05 0.03 0.003" pos="0 0 -0.024" contype="0" rgba="0.2 0.35 0.8 1"/>
      </default>
      <default class="pad">
        <geom type="sphere" size="0.004" mass="0.001" rgba="0.9 0.2 0.2 1"/>
        <site type="sphere" size="0.008"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" childclass="bioloid" pos="0 0 0.2095">
      <freejoint name="root"/>
      <geom name="torso" type="box" size="0.045 0.06 0.055" pos="0 0 0.065" mass="0.55"/>
      <geom name="head" type="sphere" size="0.04" pos="0 0 0.16" mass="0.05" class="frame"/>
      <site name="imu" pos="0 0 0.065" size="0.005"/>
      <body name="payload" pos="-0.07 0 0.07">
        <geom name="payload" type="box" size="0.025 0.025 0.025" mass="0.000001" contype="0" rgba="0.9 0.6 0.1 0.6"/>
      </body>

      <body name="r_shoulder" pos="0 -0.075 0.105">
        <joint name="r_shoulder_pitch" axis="0 1 0" range="-2.6 2.6"/>
        <geom type="box" size="0.015 0.015 0.015" mass="0.06" class="frame"/>
        <body name="r_upper_arm" pos="0 -0.02 0">
          <joint name="r_shoulder_roll" axis="1 0 0" range="-1.6 0.3"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.07" size="0.014" mass="0.06"/>
          <body name="r_forearm" pos="0 0 -0.07">
            <joint name="r_elbow" axis="0 1 0" range="-1.6 1.6"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.07" size="0.013" mass="0.06"/>
          </body>
        </body>
      </body>
      <body name="l_shoulder" pos="0 0.075 0.105">
        <joint name="l_shoulder_pitch" axis="0 1 0" range="-2.6 2.6"/>
        <geom type="box" size="0.015 0.015 0.015" mass="0.06" class="frame"/>
        <body name="l_upper_arm" pos="0 0.02 0">
          <joint name="l_shoulder_roll" axis="1 0 0" range="-0.3 1.6"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.07" size="0.014" mass="0.06"/>
          <body name="l_forearm" pos="0 0 -0.07">
            <joint name="l_elbow" axis="0 1 0" range="-1.6 1.6"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.07" size="0.013" mass="0.06"/>
          </body>
        </body>
      </body>

      <body name="r_hip" pos="0 -0.037 0">
        <joint name="r_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom type="box" size="0.02 0.02 0.012" pos="0 0 -0.015" mass="0.03" class="frame"/>
        <body name="r_hip_roll_link" pos="0 0 -0.03">
          <joint name="r_hip_roll" axis="1 0 0" range="-0.6 0.6"/>
          <geom type="box" size="0.02 0.02 0.012" mass="0.055" class="frame"/>
          <body name="r_thigh">
            <joint name="r_hip_pitch" axis="0 1 0" range="-1.6 1.0"/>
            <geom type="box" size="0.018 0.02 0.038" pos="0 0 -0.038" mass="0.125"/>
            <body name="r_shank" pos="0 0 -0.076">
              <joint name="r_knee" axis="0 1 0" range="-0.1 2.2"/>
              <geom type="box" size="0.018 0.02 0.038" pos="0 0 -0.038" mass="0.07"/>
              <body name="r_ankle" pos="0 0 -0.076">
                <joint name="r_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <geom type="box" size="0.02 0.02 0.01" mass="0.06" class="frame"/>
                <body name="r_foot">
                  <joint name="r_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <geom name="r_sole" class="sole" mass="0.06"/>
                  <site name="r_sole" pos="0 0 -0.032" size="0.004"/>
                  <geom name="r_front_right" class="pad" pos="0.05 -0.03 -0.028"/>
                  <geom name="r_front_left" class="pad" pos="0.05 0.03 -0.028"/>
                  <geom name="r_rear_right" class="pad" pos="-0.05 -0.03 -0.028"/>
                  <geom name="r_rear_left" class="pad" pos="-0.05 0.03 -0.028"/>
                  <site name="r_front_right" class="pad" pos="0.05 -0.03 -0.028"/>
                  <site name="r_front_left" class="pad" pos="0.05 0.03 -0.028"/>
                  <site name="r_rear_right" class="pad" pos="-0.05 -0.03 -0.028"/>
                  <site name="r_rear_left" class="pad" pos="-0.05 0.03 -0.028"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="l_hip" pos="0 0.037 0">
        <joint name="l_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom type="box" size="0.02 0.02 0.012" pos="0 0 -0.015" mass="0.03" class="frame"/>
        <body name="l_hip_roll_link" pos="0 0 -0.03">
          <joint name="l_hip_roll" axis="1 0 0" range="-0.6 0.6"/>
          <geom type="box" size="0.02 0.02 0.012" mass="0.055" class="frame"/>
          <body name="l_thigh">
            <joint name="l_hip_pitch" axis="0 1 0" range="-1.6 1.0"/>
            <geom type="box" size="0.018 0.02 0.038" pos="0 0 -0.038" mass="0.125"/>
            <body name="l_shank" pos="0 0 -0.076">
              <joint name="l_knee" axis="0 1 0" range="-0.1 2.2"/>
              <geom type="box" size="0.018 0.02 0.038" pos="0 0 -0.038" mass="0.07"/>
              <body name="l_ankle" pos="0 0 -0.076">
                <joint name="l_ankle_pitch" axis="0 1 0" range="-1.0 1.0"/>
                <geom type="box" size="0.02 0.02 0.01" mass="0.06" class="frame"/>
                <body name="l_foot">
                  <joint name="l_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <geom name="l_sole" class="sole" mass="0.06"/>
                  <site name="l_sole" pos="0 0 -0.032" size="0.004"/>
                  <geom name="l_front_right" class="pad" pos="0.05 -0.03 -0.028"/>
                  <geom name="l_front_left" class="pad" pos="0.05 0.03 -0.028"/>
                  <geom name="l_rear_right" class="pad" pos="-0.05 -0.03 -0.028"/>
                  <geom name="l_rear_left" class="pad" pos="-0.05 0.03 -0.028"/>
                  <site name="l_front_right" class="pad" pos="0.05 -0.03 -0.028"/>
                  <site name="l_front_left" class="pad" pos="0.05 0.03 -0.028"/>
                  <site name="l_rear_right" class="pad" pos="-0.05 -0.03 -0.028"/>
                  <site name="l_rear_left" class="pad" pos="-0.05 0.03 -0.028"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Servo-ID order: 1 r_shoulder_pitch ... 18 l_ankle_roll. -->
  <actuator>
    <general name="r_shoulder_pitch" joint="r_shoulder_pitch" class="bioloid" ctrlrange="-2.6 2.6"/>
    <general name="l_shoulder_pitch" joint="l_shoulder_pitch" class="bioloid" ctrlrange="-2.6 2.6"/>
    <general name="r_shoulder_roll" joint="r_shoulder_roll" class="bioloid" ctrlrange="-1.6 0.3"/>
    <general name="l_shoulder_roll" joint="l_shoulder_roll" class="bioloid" ctrlrange="-0.3 1.6"/>
    <general name="r_elbow" joint="r_elbow" class="bioloid" ctrlrange="-1.6 1.6"/>
    <general name="l_elbow" joint="l_elbow" class="bioloid" ctrlrange="-1.6 1.6"/>
    <general name="r_hip_yaw" joint="r_hip_yaw" class="bioloid" ctrlrange="-0.8 0.8"/>
    <general name="l_hip_yaw" joint="l_hip_yaw" class="bioloid" ctrlrange="-0.8 0.8"/>
    <general name="r_hip_roll" joint="r_hip_roll" class="bioloid" ctrlrange="-0.6 0.6"/>
    <general name="l_hip_roll" joint="l_hip_roll" class="bioloid" ctrlrange="-0.6 0.6"/>
    <general name="r_hip_pitch" joint="r_hip_pitch" class="bioloid" ctrlrange="-1.6 1.0"/>
    <general name="l_hip_pitch" joint="l_hip_pitch" class="bioloid" ctrlrange="-1.6 1.0"/>
    <general name="r_knee" joint="r_knee" class="bioloid" ctrlrange="-0.1 2.2"/>
    <general name="l_knee" joint="l_knee" class="bioloid" ctrlrange="-0.1 2.2"/>
    <general name="r_ankle_pitch" joint="r_ankle_pitch" class="bioloid" ctrlrange="-1.0 1.0"/>
    <general name="l_ankle_pitch" joint="l_ankle_pitch" class="bioloid" ctrlrange="-1.0 1.0"/>
    <general name="r_ankle_roll" joint="r_ankle_roll" class="bioloid" ctrlrange="-0.6 0.6"/>
    <general name="l_ankle_roll" joint="l_ankle_roll" class="bioloid" ctrlrange="-0.6 0.6"/>
  </actuator>

  <sensor>
    <touch name="r_front_right" site="r_front_right"/>
    <touch name="r_front_left" site="r_front_left"/>
    <touch name="r_rear_right" site="r_rear_right"/>
    <touch name="r_rear_left" site="r_rear_left"/>
    <touch name="l_front_right" site="l_front_right"/>
    <touch name="l_front_left" site="l_front_left"/>
    <touch name="l_rear_right" site="l_rear_right"/>
    <touch name="l_rear_left" site="l_rear_left"/>
  </sensor>

</mujoco>
