<!--
  padl's sword-and-shield humanoid, authored for this project.
  Proportions follow the DeepMimic humanoid3d character (MIT), converted to
  padl's frame: z up, x forward, the character's right side towards -y.
  17 bodies, a free root and 31 hinges (37 DoF); qpos has 38 numbers.
  Each 3-DoF joint is three hinges about the body-local x, y, z axes, in that
  order (MuJoCo composes them as R = Rx(a) Ry(b) Rz(c)). Elbows and knees are
  one hinge about y. Joint limits come from humanoid3d.txt with its axes mapped
  into padl's frame (x -> x, y -> z, z -> -y).
  The abdomen hinges carry more armature (0.05) than the rest (0.02): with
  0.02 its stiff, torque-limited servo (kp 1000, limit 200 N m) drove the
  implicitfast integrator unstable under random actions (MuJoCo's bad-QACC
  restart about once per 120 control steps; none in 48k steps with 0.05).
  The sword and shield do not collide with the character's own bodies (they
  still hit the floor and the blocks): the built-in mocap was recorded without
  props, and 19 % of its reference states put a prop more than 3 cm into the
  body (the blade through the head or a thigh), which made MuJoCo explode.
  PD control: position actuators (kp = stiffness, kv = damping) whose target
  range is the joint range; forces are capped at humanoid3d's torque limits.
-->
<mujoco model="humanoid_sword_shield">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.008333333333333333" integrator="implicitfast"/>
  <size memory="4M"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="2048"/>
    <map znear="0.02"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.85" rgb2="0.12 0.15 0.22" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.32 0.34 0.36" rgb2="0.24 0.26 0.28" width="512" height="512" mark="edge" markrgb="0.4 0.42 0.44"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
    <material name="skin" rgba="0.47 0.55 0.69 1"/>
    <material name="steel" rgba="0.80 0.82 0.86 1" specular="0.8" shininess="0.8"/>
    <material name="wood" rgba="0.55 0.35 0.18 1"/>
  </asset>

  <default>
    <joint type="hinge" armature="0.02" limited="true"/>
    <geom contype="1" conaffinity="1" condim="3" friction="1.0 0.005 0.0001" material="skin"/>
    <!-- sword and shield: collide with the floor and the scene's blocks (conaffinity bit 2),
         not with the character's own bodies -->
    <default class="prop"><geom contype="2" conaffinity="0"/></default>
    <position forcelimited="true" inheritrange="1"/>
    <default class="abdomen"><position kp="1000" kv="100" forcerange="-200 200"/></default>
    <default class="neck"><position kp="100" kv="10" forcerange="-50 50"/></default>
    <default class="shoulder"><position kp="400" kv="40" forcerange="-100 100"/></default>
    <default class="elbow"><position kp="300" kv="30" forcerange="-60 60"/></default>
    <default class="wrist"><position kp="100" kv="10" forcerange="-50 50"/></default>
    <default class="hip"><position kp="500" kv="50" forcerange="-200 200"/></default>
    <default class="knee"><position kp="500" kv="50" forcerange="-150 150"/></default>
    <default class="ankle"><position kp="400" kv="40" forcerange="-90 90"/></default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0.2 -1" directional="true" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <geom name="floor" type="plane" conaffinity="3" size="0 0 0.05" material="grid" friction="1.0 0.005 0.0001"/>

    <body name="pelvis" pos="0 0 0.89">
      <camera name="track" mode="trackcom" pos="2.4 -2.4 0.75" xyaxes="0.7071 0.7071 0 -0.06 0.06 1"/>
      <freejoint name="root"/>
      <geom name="pelvis" type="sphere" size="0.09" pos="0 0 0.07" mass="6"/>

      <body name="torso" pos="0 0 0.236151">
        <joint name="abdomen_x" axis="1 0 0" range="-1.2 1.2" armature="0.05"/>
        <joint name="abdomen_y" axis="0 1 0" range="-1.2 1.2" armature="0.05"/>
        <joint name="abdomen_z" axis="0 0 1" range="-1.2 1.2" armature="0.05"/>
        <geom name="torso" type="sphere" size="0.11" pos="0 0 0.12" mass="14"/>

        <body name="head" pos="0 0 0.223894">
          <joint name="neck_x" axis="1 0 0" range="-1 1"/>
          <joint name="neck_y" axis="0 1 0" range="-1 1"/>
          <joint name="neck_z" axis="0 0 1" range="-1 1"/>
          <geom name="head" type="sphere" size="0.1025" pos="0 0 0.175" mass="2"/>
        </body>

        <body name="right_upper_arm" pos="-0.02405 -0.18311 0.2435">
          <joint name="right_shoulder_x" axis="1 0 0" range="-3.14 0.5"/>
          <joint name="right_shoulder_y" axis="0 1 0" range="-3.14 0.7"/>
          <joint name="right_shoulder_z" axis="0 0 1" range="-1.5 1.5"/>
          <geom name="right_upper_arm" type="capsule" fromto="0 0 -0.05 0 0 -0.23" size="0.045" mass="1.5"/>

          <body name="right_lower_arm" pos="0 0 -0.274788">
            <joint name="right_elbow" axis="0 1 0" range="-3.14 0"/>
            <geom name="right_lower_arm" type="capsule" fromto="0 0 -0.0525 0 0 -0.1875" size="0.04" mass="1"/>

            <body name="right_hand" pos="0 0 -0.258947">
              <joint name="right_hand_x" axis="1 0 0" range="-1.0 1.0"/>
              <joint name="right_hand_y" axis="0 1 0" range="-1.2 1.2"/>
              <joint name="right_hand_z" axis="0 0 1" range="-1.0 1.0"/>
              <geom name="right_hand" type="sphere" size="0.04" mass="0.5"/>

              <!-- ~0.8 m blade along the hand's local x axis, from a short grip -->
              <body name="sword" pos="0.04 0 0">
                <geom name="sword_guard" class="prop" type="box" size="0.01 0.05 0.012" pos="0.01 0 0" material="steel" mass="0.1"/>
                <geom name="sword_blade" class="prop" type="capsule" fromto="0.02 0 0 0.80 0 0" size="0.014" material="steel" mass="0.4"/>
                <site name="sword_tip" pos="0.814 0 0" size="0.01"/>
              </body>
            </body>
          </body>
        </body>

        <body name="left_upper_arm" pos="-0.02405 0.18311 0.2435">
          <joint name="left_shoulder_x" axis="1 0 0" range="-0.5 3.14"/>
          <joint name="left_shoulder_y" axis="0 1 0" range="-3.14 0.7"/>
          <joint name="left_shoulder_z" axis="0 0 1" range="-1.5 1.5"/>
          <geom name="left_upper_arm" type="capsule" fromto="0 0 -0.05 0 0 -0.23" size="0.045" mass="1.5"/>

          <body name="left_lower_arm" pos="0 0 -0.274788">
            <joint name="left_elbow" axis="0 1 0" range="-3.14 0"/>
            <geom name="left_lower_arm" type="capsule" fromto="0 0 -0.0525 0 0 -0.1875" size="0.04" mass="1"/>

            <!-- round shield strapped to the outside of the forearm, face along +y -->
            <body name="shield" pos="0 0.07 -0.12">
              <geom name="shield" class="prop" type="cylinder" size="0.25 0.012" euler="1.5707963267948966 0 0" material="wood" mass="1.5"/>
            </body>

            <body name="left_hand" pos="0 0 -0.258947">
              <geom name="left_hand" type="sphere" size="0.04" mass="0.5"/>
            </body>
          </body>
        </body>
      </body>

      <body name="right_thigh" pos="0 -0.084887 0">
        <joint name="right_hip_x" axis="1 0 0" range="-1.2 1.2"/>
        <joint name="right_hip_y" axis="0 1 0" range="-2.57 1.57"/>
        <joint name="right_hip_z" axis="0 0 1" range="-1 1"/>
        <geom name="right_thigh" type="capsule" fromto="0 0 -0.06 0 0 -0.36" size="0.055" mass="4.5"/>

        <body name="right_shin" pos="0 0 -0.421546">
          <joint name="right_knee" axis="0 1 0" range="0 3.14"/>
          <geom name="right_shin" type="capsule" fromto="0 0 -0.045 0 0 -0.355" size="0.05" mass="3"/>

          <body name="right_foot" pos="0 0 -0.40987">
            <joint name="right_ankle_x" axis="1 0 0" range="-1 1"/>
            <joint name="right_ankle_y" axis="0 1 0" range="-1.57 1.57"/>
            <joint name="right_ankle_z" axis="0 0 1" range="-1 1"/>
            <geom name="right_foot" type="box" size="0.0885 0.045 0.0275" pos="0.045 0 -0.0225" mass="1"/>
          </body>
        </body>
      </body>

      <body name="left_thigh" pos="0 0.084887 0">
        <joint name="left_hip_x" axis="1 0 0" range="-1.2 1.2"/>
        <joint name="left_hip_y" axis="0 1 0" range="-2.57 1.57"/>
        <joint name="left_hip_z" axis="0 0 1" range="-1 1"/>
        <geom name="left_thigh" type="capsule" fromto="0 0 -0.06 0 0 -0.36" size="0.055" mass="4.5"/>

        <body name="left_shin" pos="0 0 -0.421546">
          <joint name="left_knee" axis="0 1 0" range="0 3.14"/>
          <geom name="left_shin" type="capsule" fromto="0 0 -0.045 0 0 -0.355" size="0.05" mass="3"/>

          <body name="left_foot" pos="0 0 -0.40987">
            <joint name="left_ankle_x" axis="1 0 0" range="-1 1"/>
            <joint name="left_ankle_y" axis="0 1 0" range="-1.57 1.57"/>
            <joint name="left_ankle_z" axis="0 0 1" range="-1 1"/>
            <geom name="left_foot" type="box" size="0.0885 0.045 0.0275" pos="0.045 0 -0.0225" mass="1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="abdomen_x" joint="abdomen_x" class="abdomen"/>
    <position name="abdomen_y" joint="abdomen_y" class="abdomen"/>
    <position name="abdomen_z" joint="abdomen_z" class="abdomen"/>
    <position name="neck_x" joint="neck_x" class="neck"/>
    <position name="neck_y" joint="neck_y" class="neck"/>
    <position name="neck_z" joint="neck_z" class="neck"/>
    <position name="right_shoulder_x" joint="right_shoulder_x" class="shoulder"/>
    <position name="right_shoulder_y" joint="right_shoulder_y" class="shoulder"/>
    <position name="right_shoulder_z" joint="right_shoulder_z" class="shoulder"/>
    <position name="right_elbow" joint="right_elbow" class="elbow"/>
    <position name="right_hand_x" joint="right_hand_x" class="wrist"/>
    <position name="right_hand_y" joint="right_hand_y" class="wrist"/>
    <position name="right_hand_z" joint="right_hand_z" class="wrist"/>
    <position name="left_shoulder_x" joint="left_shoulder_x" class="shoulder"/>
    <position name="left_shoulder_y" joint="left_shoulder_y" class="shoulder"/>
    <position name="left_shoulder_z" joint="left_shoulder_z" class="shoulder"/>
    <position name="left_elbow" joint="left_elbow" class="elbow"/>
    <position name="right_hip_x" joint="right_hip_x" class="hip"/>
    <position name="right_hip_y" joint="right_hip_y" class="hip"/>
    <position name="right_hip_z" joint="right_hip_z" class="hip"/>
    <position name="right_knee" joint="right_knee" class="knee"/>
    <position name="right_ankle_x" joint="right_ankle_x" class="ankle"/>
    <position name="right_ankle_y" joint="right_ankle_y" class="ankle"/>
    <position name="right_ankle_z" joint="right_ankle_z" class="ankle"/>
    <position name="left_hip_x" joint="left_hip_x" class="hip"/>
    <position name="left_hip_y" joint="left_hip_y" class="hip"/>
    <position name="left_hip_z" joint="left_hip_z" class="hip"/>
    <position name="left_knee" joint="left_knee" class="knee"/>
    <position name="left_ankle_x" joint="left_ankle_x" class="ankle"/>
    <position name="left_ankle_y" joint="left_ankle_y" class="ankle"/>
    <position name="left_ankle_z" joint="left_ankle_z" class="ankle"/>
  </actuator>

  <!-- per-body ground contact: number of contacts between the body and the floor -->
  <sensor>
    <contact name="contact_pelvis" body1="pelvis" geom2="floor" data="found" num="1"/>
    <contact name="contact_torso" body1="torso" geom2="floor" data="found" num="1"/>
    <contact name="contact_head" body1="head" geom2="floor" data="found" num="1"/>
    <contact name="contact_right_upper_arm" body1="right_upper_arm" geom2="floor" data="found" num="1"/>
    <contact name="contact_right_lower_arm" body1="right_lower_arm" geom2="floor" data="found" num="1"/>
    <contact name="contact_right_hand" body1="right_hand" geom2="floor" data="found" num="1"/>
    <contact name="contact_sword" body1="sword" geom2="floor" data="found" num="1"/>
    <contact name="contact_left_upper_arm" body1="left_upper_arm" geom2="floor" data="found" num="1"/>
    <contact name="contact_left_lower_arm" body1="left_lower_arm" geom2="floor" data="found" num="1"/>
    <contact name="contact_shield" body1="shield" geom2="floor" data="found" num="1"/>
    <contact name="contact_left_hand" body1="left_hand" geom2="floor" data="found" num="1"/>
    <contact name="contact_right_thigh" body1="right_thigh" geom2="floor" data="found" num="1"/>
    <contact name="contact_right_shin" body1="right_shin" geom2="floor" data="found" num="1"/>
    <contact name="contact_right_foot" body1="right_foot" geom2="floor" data="found" num="1"/>
    <contact name="contact_left_thigh" body1="left_thigh" geom2="floor" data="found" num="1"/>
    <contact name="contact_left_shin" body1="left_shin" geom2="floor" data="found" num="1"/>
    <contact name="contact_left_foot" body1="left_foot" geom2="floor" data="found" num="1"/>
  </sensor>
</mujoco>
