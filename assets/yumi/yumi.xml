<!--
  ABB YuMi (IRB 14000) for MuJoCo, written by the hrc_sim project: primitive collision geoms,
  the Orebro description's coarse STL meshes (assets/, BSD, assets/LICENSE) as visual geoms.

  Kinematics: joint origins, axes and limits of the Orebro University URDF
  (orebro_yumi_description/yumi.urdf, BSD); elbow offset kept at the URDF's 41.88 mm.
  Masses and inertias: realistic estimates (see README.md, "URDF to MJCF derivation").
  Frames: every body frame equals the URDF link frame of the same name; every arm joint
  turns about its body's local z axis, like the URDF. `yumi_body` is the root body at
  this file's origin; a parent scene attaches it 0.1 m above the table top (URDF world_joint).
  Units: m, kg, s, rad.
-->
<mujoco model="yumi">
  <compiler angle="radian" autolimits="true" meshdir="assets"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="yumi">
      <joint axis="0 0 1" armature="0.04" actuatorgravcomp="true"/>
      <position inheritrange="1"/>
      <site group="4" rgba="1 0.3 0.1 1" size="0.004"/>
      <!-- Arm axes. Joint damping: gearbox viscous friction (det2stoc estimates). kp sets the
           servo bandwidth (about 36-50 rad/s at home), kv plus the joint damping makes it about
           critically damped there; forcerange is our torque budget, twice the worst static
           gravity + payload torque on axes 1, 2, 7, 3 (see README). -->
      <default class="axis_1">
        <joint damping="1.06"/>
        <position kp="400" kv="22" forcerange="-42 42"/>
      </default>
      <default class="axis_2">
        <joint damping="1.09"/>
        <position kp="400" kv="22" forcerange="-42 42"/>
      </default>
      <default class="axis_7">
        <joint damping="0.61"/>
        <position kp="250" kv="12" forcerange="-24 24"/>
      </default>
      <default class="axis_3">
        <joint damping="0.08"/>
        <position kp="250" kv="12.5" forcerange="-24 24"/>
      </default>
      <default class="axis_4">
        <joint damping="0.08"/>
        <position kp="100" kv="4" forcerange="-8 8"/>
      </default>
      <default class="axis_5">
        <joint damping="0.08"/>
        <position kp="100" kv="4" forcerange="-8 8"/>
      </default>
      <default class="axis_6">
        <joint damping="0.1"/>
        <position kp="100" kv="4" forcerange="-8 8"/>
      </default>
      <!-- Smart-gripper finger: prismatic, 0..25 mm per finger; the armature stands for the
           lead screw's reflected motor inertia. -->
      <default class="finger">
        <joint type="slide" axis="-1 0 0" range="0 0.025" armature="0.1" damping="2"
               actuatorgravcomp="false"/>
      </default>
      <default class="tcp">
        <site type="sphere" size="0.005"/>
      </default>
      <!-- Visual geoms: the Orebro coarse STL meshes (assets/, BSD, see assets/LICENSE) in the
           URDF link frames; group 2, no contacts, no mass (every body has an explicit inertial). -->
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2" density="0" material="yumi_white"/>
        <default class="visual_dark">
          <geom material="yumi_dark"/>
        </default>
        <default class="visual_finger">
          <geom material="yumi_finger"/>
        </default>
      </default>
      <!-- Collision geoms: group 3, massless, hidden by default in the viewer. -->
      <default class="collision">
        <geom group="3" density="0" rgba="0.5 0.5 0.9 0.4" condim="3" friction="0.8 0.005 0.0001"/>
        <!-- Finger pads: rubber-like friction and torsional friction so that a 0.3 kg item
             does not slip or spin (needs the 20 N grip of the smart gripper). -->
        <default class="pad">
          <geom condim="4" friction="1.2 0.02 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"
                priority="1"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <!-- The real robot: light grey covers, a dark flange and dark grey smart grippers. -->
    <material name="yumi_white" rgba="0.86 0.87 0.87 1" specular="0.3" shininess="0.4"/>
    <material name="yumi_dark" rgba="0.22 0.23 0.25 1" specular="0.2" shininess="0.3"/>
    <material name="yumi_finger" rgba="0.12 0.12 0.13 1" specular="0.1" shininess="0.2"/>
    <!-- Coarse STL meshes of the Orebro YuMi description (metres, the URDF's link frames; the
         URDF uses them as collision meshes, we use them for looks only). -->
    <mesh name="yumi_mesh_body" file="body.stl"/>
    <mesh name="yumi_mesh_link_1" file="link_1.stl"/>
    <mesh name="yumi_mesh_link_2" file="link_2.stl"/>
    <mesh name="yumi_mesh_link_3" file="link_3.stl"/>
    <mesh name="yumi_mesh_link_4" file="link_4.stl"/>
    <mesh name="yumi_mesh_link_5" file="link_5.stl"/>
    <mesh name="yumi_mesh_link_6" file="link_6.stl"/>
    <mesh name="yumi_mesh_link_7" file="link_7.stl"/>
    <mesh name="yumi_mesh_gripper_base" file="gripper_base.stl"/>
    <mesh name="yumi_mesh_gripper_finger" file="gripper_finger.stl"/>
  </asset>

  <worldbody>
    <!-- URDF yumi_body (fixed to its parent). Its inertial is the lumped torso + controller:
         38 kg (ABB) minus both arms and grippers; see README. -->
    <body name="yumi_body" childclass="yumi">
      <inertial pos="-0.1129 0 0.1855" mass="20.922" diaginertia="0.846 0.997 0.707"/>
      <geom class="visual" mesh="yumi_mesh_body"/>
      <!-- Collision: the feet plate (the 399 x 496 mm footprint, bottom 0.1 m below the origin),
           the rear base (controller), the torso, and the shoulder block between the arm mounts. -->
      <geom class="collision" type="box" pos="-0.1129 0 -0.0805" size="0.2478 0.1997 0.0195"/>
      <geom class="collision" type="box" pos="-0.23 0 0.045" size="0.13 0.19 0.105"/>
      <geom class="collision" type="box" pos="-0.105 0 0.17" size="0.135 0.095 0.23"/>
      <geom class="collision" type="box" pos="-0.04 0 0.43" size="0.09 0.06 0.0409"/>

    <!-- ===================== right arm (r) ===================== -->
    <!-- URDF yumi_joint_1_r: xyz 0.05355 -0.0725 0.41492, rpy -0.9795 -0.5682 -2.3155 -->
    <body name="yumi_link_1_r" pos="0.05355 -0.0725 0.41492" quat="0.219254576 -0.40779636 0.314289828 -0.828765023" gravcomp="1">
      <inertial pos="0.01312 -0.01793 0.05098" mass="1.68708" fullinertia="5.4982e-03 5.4638e-03 3.4167e-03 3.2150e-04 -8.3914e-04 1.1132e-03"/>
      <joint name="yumi_joint_1_r" class="axis_1" range="-2.94087978961 2.94087978961"/>
      <geom class="visual" mesh="yumi_mesh_link_1"/>
      <geom class="collision" type="cylinder" fromto="0 0 0.01 0 0 0.088" size="0.052"/>
      <geom class="collision" type="cylinder" fromto="0.03 -0.075 0.1 0.03 0.06 0.1" size="0.047"/>
      <!-- URDF yumi_joint_2_r: xyz 0.03 0 0.1, rpy pi/2 0 0 -->
      <body name="yumi_link_2_r" pos="0.03 0 0.1" quat="0.707106781 0.707106781 0 0" gravcomp="1">
        <inertial pos="-0.01493 0.06651 -0.01483" mass="2.25414" fullinertia="1.0969e-02 4.4080e-03 1.0781e-02 1.4697e-03 2.6360e-04 -1.3496e-03"/>
        <joint name="yumi_joint_2_r" class="axis_2" range="-2.50454747661 0.759218224618"/>
        <geom class="visual" mesh="yumi_mesh_link_2"/>
        <geom class="collision" type="cylinder" fromto="0 0 -0.075 0 0 0.05" size="0.047"/>
        <geom class="collision" type="capsule" fromto="-0.03 0.04 0 -0.03 0.125 0" size="0.046"/>
        <!-- URDF yumi_joint_7_r: xyz -0.03 0.17283 0, rpy -pi/2 0 0 -->
        <body name="yumi_link_3_r" pos="-0.03 0.17283 0" quat="0.707106781 -0.707106781 0 0" gravcomp="1">
          <inertial pos="-0.01976 -0.01958 0.04352" mass="1.17909" fullinertia="3.0265e-03 3.1912e-03 2.0561e-03 -3.5028e-04 6.8452e-04 6.6069e-04"/>
          <joint name="yumi_joint_7_r" class="axis_7" range="-2.94087978961 2.94087978961"/>
          <geom class="visual" mesh="yumi_mesh_link_3"/>
          <geom class="collision" type="cylinder" fromto="0 0 0.01 0 0 0.07" size="0.046"/>
          <geom class="collision" type="cylinder" fromto="-0.04188 -0.078 0.07873 -0.04188 0.045 0.07873" size="0.047"/>
          <!-- URDF yumi_joint_3_r: xyz -0.04188 0 0.07873, rpy pi/2 -pi/2 0 -->
          <body name="yumi_link_4_r" pos="-0.04188 0 0.07873" quat="0.5 0.5 -0.5 0.5" gravcomp="1">
            <inertial pos="0.01968 0.05714 -0.01391" mass="1.83037" fullinertia="7.7475e-03 3.3041e-03 7.7226e-03 -1.4408e-03 -3.1478e-04 -9.6606e-04"/>
            <joint name="yumi_joint_3_r" class="axis_3" range="-2.15548162621 1.3962634016"/>
            <geom class="visual" mesh="yumi_mesh_link_4"/>
            <geom class="collision" type="cylinder" fromto="0 0 -0.078 0 0 0.046" size="0.047"/>
            <geom class="collision" type="capsule" fromto="0.0405 0.045 0 0.0405 0.125 0" size="0.043"/>
            <!-- URDF yumi_joint_4_r: xyz 0.0405 0.16461 0, rpy -pi/2 0 0 -->
            <body name="yumi_link_5_r" pos="0.0405 0.16461 0" quat="0.707106781 -0.707106781 0 0" gravcomp="1">
              <inertial pos="-0.00920 -0.02047 0.04449" mass="0.68372" fullinertia="1.5626e-03 1.4541e-03 7.8515e-04 -9.5385e-05 2.4845e-04 4.3934e-04"/>
              <joint name="yumi_joint_4_r" class="axis_4" range="-5.06145483078 5.06145483078"/>
              <geom class="visual" mesh="yumi_mesh_link_5"/>
              <geom class="collision" type="cylinder" fromto="0 0 0.01 0 0 0.085" size="0.041"/>
              <geom class="collision" type="cylinder" fromto="-0.027 -0.069 0.10039 -0.027 0.031 0.10039" size="0.031"/>
              <!-- URDF yumi_joint_5_r: xyz -0.027 0 0.10039, rpy pi/2 0 0 -->
              <body name="yumi_link_6_r" pos="-0.027 0 0.10039" quat="0.707106781 0.707106781 0 0" gravcomp="1">
                <inertial pos="0.01233 -0.01222 -0.00743" mass="0.627544" fullinertia="7.8545e-04 7.8671e-04 7.3731e-04 -5.8668e-06 -2.4088e-05 2.1728e-05"/>
                <joint name="yumi_joint_5_r" class="axis_5" range="-1.53588974176 2.40855436775"/>
                <geom class="visual" mesh="yumi_mesh_link_6"/>
                <geom class="collision" type="cylinder" fromto="0 0 -0.066 0 0 0.026" size="0.032"/>
                <geom class="collision" type="cylinder" fromto="0.027 -0.012 0 0.027 0.018 0" size="0.033"/>
                <!-- URDF yumi_joint_6_r: xyz 0.027 0.029 0, rpy -pi/2 0 0 -->
                <body name="yumi_link_7_r" pos="0.027 0.029 0" quat="0.707106781 -0.707106781 0 0" gravcomp="1">
                  <inertial pos="0.00013 -0.00030 -0.00701" mass="0.0748575" fullinertia="2.1267e-05 2.0904e-05 2.5923e-05 4.5979e-08 -1.2011e-08 5.7494e-07"/>
                  <joint name="yumi_joint_6_r" class="axis_6" range="-3.99680398707 3.99680398707"/>
                  <geom class="visual_dark" mesh="yumi_mesh_link_7"/>
                  <geom class="collision" type="cylinder" fromto="0 0 -0.005 0 0 0.007" size="0.0315"/>
                  <!-- URDF yumi_link_7_r_joint (fixed): xyz 0 0 0.007, rpy 0 0 pi -->
                  <body name="gripper_r_base" pos="0 0 0.007" quat="0 0 0 1" gravcomp="1">
                    <inertial pos="0.0099 0.0142 0.0398" mass="0.19" diaginertia="0.00021 0.00024 0.00009"/>
                    <geom class="visual_dark" mesh="yumi_mesh_gripper_base"/>
                    <geom class="collision" type="box" pos="0 0 0.042" size="0.0416 0.0345 0.042"/>
                    <site name="tcp_r" pos="0 0 0.136" class="tcp"/>
                    <!-- URDF gripper_r_joint: xyz 0 -0.0065 0.0837, axis -1 0 0 -->
                    <body name="gripper_r_finger_r" pos="0 -0.0065 0.0837" gravcomp="1">
                      <inertial pos="-0.0055 0.0061 0.0261" mass="0.02" diaginertia="5.3e-06 4.7e-06 9.5e-07"/>
                      <joint name="gripper_r_joint" class="finger"/>
                      <geom class="visual_finger" mesh="yumi_mesh_gripper_finger"/>
                      <geom class="collision" type="box" pos="-0.0064 0.0061 0.0261" size="0.0045 0.0106 0.0261"/>
                      <geom class="pad" type="box" pos="-0.001 0.0061 0.0386" size="0.001 0.0095 0.0134"/>
                    </body>
                    <!-- URDF gripper_r_joint_m: xyz 0 0.0065 0.0837, rpy 0 0 pi, axis -1 0 0 (mimic) -->
                    <body name="gripper_r_finger_l" pos="0 0.0065 0.0837" quat="0 0 0 1" gravcomp="1">
                      <inertial pos="-0.0055 0.0061 0.0261" mass="0.02" diaginertia="5.3e-06 4.7e-06 9.5e-07"/>
                      <joint name="gripper_r_joint_m" class="finger"/>
                      <geom class="visual_finger" mesh="yumi_mesh_gripper_finger"/>
                      <geom class="collision" type="box" pos="-0.0064 0.0061 0.0261" size="0.0045 0.0106 0.0261"/>
                      <geom class="pad" type="box" pos="-0.001 0.0061 0.0386" size="0.001 0.0095 0.0134"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- ===================== left arm (l) ===================== -->
    <!-- URDF yumi_joint_1_l: xyz 0.05355 0.0725 0.41492, rpy 0.9781 -0.5716 2.3180 -->
    <body name="yumi_link_1_l" pos="0.05355 0.0725 0.41492" quat="0.21763236 0.40848028 0.313436734 0.829178769" gravcomp="1">
      <inertial pos="0.01312 -0.01793 0.05098" mass="1.68707" fullinertia="5.4981e-03 5.4638e-03 3.4167e-03 3.2150e-04 -8.3914e-04 1.1132e-03"/>
      <joint name="yumi_joint_1_l" class="axis_1" range="-2.94087978961 2.94087978961"/>
      <geom class="visual" mesh="yumi_mesh_link_1"/>
      <geom class="collision" type="cylinder" fromto="0 0 0.01 0 0 0.088" size="0.052"/>
      <geom class="collision" type="cylinder" fromto="0.03 -0.075 0.1 0.03 0.06 0.1" size="0.047"/>
      <!-- URDF yumi_joint_2_l: xyz 0.03 0 0.1, rpy pi/2 0 0 -->
      <body name="yumi_link_2_l" pos="0.03 0 0.1" quat="0.707106781 0.707106781 0 0" gravcomp="1">
        <inertial pos="-0.01493 0.06651 -0.01483" mass="2.25401" fullinertia="1.0968e-02 4.4078e-03 1.0780e-02 1.4696e-03 2.6359e-04 -1.3496e-03"/>
        <joint name="yumi_joint_2_l" class="axis_2" range="-2.50454747661 0.759218224618"/>
        <geom class="visual" mesh="yumi_mesh_link_2"/>
        <geom class="collision" type="cylinder" fromto="0 0 -0.075 0 0 0.05" size="0.047"/>
        <geom class="collision" type="capsule" fromto="-0.03 0.04 0 -0.03 0.125 0" size="0.046"/>
        <!-- URDF yumi_joint_7_l: xyz -0.03 0.17283 0, rpy -pi/2 0 0 -->
        <body name="yumi_link_3_l" pos="-0.03 0.17283 0" quat="0.707106781 -0.707106781 0 0" gravcomp="1">
          <inertial pos="-0.01976 -0.01958 0.04352" mass="1.14796" fullinertia="2.9466e-03 3.1070e-03 2.0019e-03 -3.4103e-04 6.6644e-04 6.4325e-04"/>
          <joint name="yumi_joint_7_l" class="axis_7" range="-2.94087978961 2.94087978961"/>
          <geom class="visual" mesh="yumi_mesh_link_3"/>
          <geom class="collision" type="cylinder" fromto="0 0 0.01 0 0 0.07" size="0.046"/>
          <geom class="collision" type="cylinder" fromto="-0.04188 -0.078 0.07873 -0.04188 0.045 0.07873" size="0.047"/>
          <!-- URDF yumi_joint_3_l: xyz -0.04188 0 0.07873, rpy pi/2 -pi/2 0 -->
          <body name="yumi_link_4_l" pos="-0.04188 0 0.07873" quat="0.5 0.5 -0.5 0.5" gravcomp="1">
            <inertial pos="0.01968 0.05714 -0.01391" mass="1.83034" fullinertia="7.7474e-03 3.3041e-03 7.7224e-03 -1.4408e-03 -3.1478e-04 -9.6604e-04"/>
            <joint name="yumi_joint_3_l" class="axis_3" range="-2.15548162621 1.3962634016"/>
            <geom class="visual" mesh="yumi_mesh_link_4"/>
            <geom class="collision" type="cylinder" fromto="0 0 -0.078 0 0 0.046" size="0.047"/>
            <geom class="collision" type="capsule" fromto="0.0405 0.045 0 0.0405 0.125 0" size="0.043"/>
            <!-- URDF yumi_joint_4_l: xyz 0.0405 0.16461 0, rpy -pi/2 0 0 -->
            <body name="yumi_link_5_l" pos="0.0405 0.16461 0" quat="0.707106781 -0.707106781 0 0" gravcomp="1">
              <inertial pos="-0.00920 -0.02047 0.04449" mass="0.683703" fullinertia="1.5626e-03 1.4541e-03 7.8513e-04 -9.5382e-05 2.4844e-04 4.3933e-04"/>
              <joint name="yumi_joint_4_l" class="axis_4" range="-5.06145483078 5.06145483078"/>
              <geom class="visual" mesh="yumi_mesh_link_5"/>
              <geom class="collision" type="cylinder" fromto="0 0 0.01 0 0 0.085" size="0.041"/>
              <geom class="collision" type="cylinder" fromto="-0.027 -0.069 0.10039 -0.027 0.031 0.10039" size="0.031"/>
              <!-- URDF yumi_joint_5_l: xyz -0.027 0 0.10039, rpy pi/2 0 0 -->
              <body name="yumi_link_6_l" pos="-0.027 0 0.10039" quat="0.707106781 0.707106781 0 0" gravcomp="1">
                <inertial pos="0.01233 -0.01222 -0.00743" mass="0.606118" fullinertia="7.5863e-04 7.5985e-04 7.1213e-04 -5.6665e-06 -2.3265e-05 2.0986e-05"/>
                <joint name="yumi_joint_5_l" class="axis_5" range="-1.53588974176 2.40855436775"/>
                <geom class="visual" mesh="yumi_mesh_link_6"/>
                <geom class="collision" type="cylinder" fromto="0 0 -0.066 0 0 0.026" size="0.032"/>
                <geom class="collision" type="cylinder" fromto="0.027 -0.012 0 0.027 0.018 0" size="0.033"/>
                <!-- URDF yumi_joint_6_l: xyz 0.027 0.029 0, rpy -pi/2 0 0 -->
                <body name="yumi_link_7_l" pos="0.027 0.029 0" quat="0.707106781 -0.707106781 0 0" gravcomp="1">
                  <inertial pos="0.00013 -0.00030 -0.00701" mass="0.0721865" fullinertia="2.0508e-05 2.0158e-05 2.4998e-05 4.4339e-08 -1.1582e-08 5.5442e-07"/>
                  <joint name="yumi_joint_6_l" class="axis_6" range="-3.99680398707 3.99680398707"/>
                  <geom class="visual_dark" mesh="yumi_mesh_link_7"/>
                  <geom class="collision" type="cylinder" fromto="0 0 -0.005 0 0 0.007" size="0.0315"/>
                  <!-- URDF yumi_link_7_l_joint (fixed): xyz 0 0 0.007, rpy 0 0 pi -->
                  <body name="gripper_l_base" pos="0 0 0.007" quat="0 0 0 1" gravcomp="1">
                    <inertial pos="0.0099 0.0142 0.0398" mass="0.19" diaginertia="0.00021 0.00024 0.00009"/>
                    <geom class="visual_dark" mesh="yumi_mesh_gripper_base"/>
                    <geom class="collision" type="box" pos="0 0 0.042" size="0.0416 0.0345 0.042"/>
                    <site name="tcp_l" pos="0 0 0.136" class="tcp"/>
                    <!-- URDF gripper_l_joint: xyz 0 -0.0065 0.0837, axis -1 0 0 -->
                    <body name="gripper_l_finger_r" pos="0 -0.0065 0.0837" gravcomp="1">
                      <inertial pos="-0.0055 0.0061 0.0261" mass="0.02" diaginertia="5.3e-06 4.7e-06 9.5e-07"/>
                      <joint name="gripper_l_joint" class="finger"/>
                      <geom class="visual_finger" mesh="yumi_mesh_gripper_finger"/>
                      <geom class="collision" type="box" pos="-0.0064 0.0061 0.0261" size="0.0045 0.0106 0.0261"/>
                      <geom class="pad" type="box" pos="-0.001 0.0061 0.0386" size="0.001 0.0095 0.0134"/>
                    </body>
                    <!-- URDF gripper_l_joint_m: xyz 0 0.0065 0.0837, rpy 0 0 pi, axis -1 0 0 (mimic) -->
                    <body name="gripper_l_finger_l" pos="0 0.0065 0.0837" quat="0 0 0 1" gravcomp="1">
                      <inertial pos="-0.0055 0.0061 0.0261" mass="0.02" diaginertia="5.3e-06 4.7e-06 9.5e-07"/>
                      <joint name="gripper_l_joint_m" class="finger"/>
                      <geom class="visual_finger" mesh="yumi_mesh_gripper_finger"/>
                      <geom class="collision" type="box" pos="-0.0064 0.0061 0.0261" size="0.0045 0.0106 0.0261"/>
                      <geom class="pad" type="box" pos="-0.001 0.0061 0.0386" size="0.001 0.0095 0.0134"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    </body>
  </worldbody>

  <contact>
    <!-- Fingers of one hand touch each other when closed on nothing, by design. -->
    <exclude body1="gripper_r_finger_r" body2="gripper_r_finger_l"/>
    <exclude body1="gripper_l_finger_r" body2="gripper_l_finger_l"/>
    <!-- yumi_body is welded to its parent, so MuJoCo's parent-child filter does not cover the
         shoulder; the wrist housings of link 5 and the flange of link 7 overlap by design. -->
    <exclude body1="yumi_body" body2="yumi_link_1_r"/>
    <exclude body1="yumi_body" body2="yumi_link_1_l"/>
    <exclude body1="yumi_link_5_r" body2="yumi_link_7_r"/>
    <exclude body1="yumi_link_5_l" body2="yumi_link_7_l"/>
  </contact>

  <tendon>
    <!-- Mean finger opening (m): what the gripper actuator drives. -->
    <fixed name="gripper_r_split">
      <joint joint="gripper_r_joint" coef="0.5"/>
      <joint joint="gripper_r_joint_m" coef="0.5"/>
    </fixed>
    <fixed name="gripper_l_split">
      <joint joint="gripper_l_joint" coef="0.5"/>
      <joint joint="gripper_l_joint_m" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <!-- The URDF's <mimic>: the second finger follows the first one-to-one. -->
    <joint name="gripper_r_mimic" joint1="gripper_r_joint_m" joint2="gripper_r_joint"
           polycoef="0 1 0 0 0" solref="0.005 1" solimp="0.95 0.99 0.001"/>
    <joint name="gripper_l_mimic" joint1="gripper_l_joint_m" joint2="gripper_l_joint"
           polycoef="0 1 0 0 0" solref="0.005 1" solimp="0.95 0.99 0.001"/>
  </equality>

  <actuator>
    <position name="act_yumi_joint_1_r" joint="yumi_joint_1_r" class="axis_1"/>
    <position name="act_yumi_joint_2_r" joint="yumi_joint_2_r" class="axis_2"/>
    <position name="act_yumi_joint_7_r" joint="yumi_joint_7_r" class="axis_7"/>
    <position name="act_yumi_joint_3_r" joint="yumi_joint_3_r" class="axis_3"/>
    <position name="act_yumi_joint_4_r" joint="yumi_joint_4_r" class="axis_4"/>
    <position name="act_yumi_joint_5_r" joint="yumi_joint_5_r" class="axis_5"/>
    <position name="act_yumi_joint_6_r" joint="yumi_joint_6_r" class="axis_6"/>
    <position name="act_gripper_r" tendon="gripper_r_split" class="yumi" kp="4000" kv="60"
              ctrlrange="0 0.025" forcerange="-40 40" inheritrange="0"/>
    <position name="act_yumi_joint_1_l" joint="yumi_joint_1_l" class="axis_1"/>
    <position name="act_yumi_joint_2_l" joint="yumi_joint_2_l" class="axis_2"/>
    <position name="act_yumi_joint_7_l" joint="yumi_joint_7_l" class="axis_7"/>
    <position name="act_yumi_joint_3_l" joint="yumi_joint_3_l" class="axis_3"/>
    <position name="act_yumi_joint_4_l" joint="yumi_joint_4_l" class="axis_4"/>
    <position name="act_yumi_joint_5_l" joint="yumi_joint_5_l" class="axis_5"/>
    <position name="act_yumi_joint_6_l" joint="yumi_joint_6_l" class="axis_6"/>
    <position name="act_gripper_l" tendon="gripper_l_split" class="yumi" kp="4000" kv="60"
              ctrlrange="0 0.025" forcerange="-40 40" inheritrange="0"/>
  </actuator>

  <keyframe>
    <!-- YuMi's usual home / calibration pose, ABB axis order 1..7: right (0, -130, 30, 0, 40, 0,
         -135) deg, left (0, -130, 30, 0, 40, 0, 135) deg (the FACTS mirror rule), written here in
         chain order 1, 2, 7, 3, 4, 5, 6; grippers open (25 mm per finger). -->
    <key name="home"
         qpos="0 -2.26892803 -2.35619449 0.52359878 0 0.6981317 0  0.025 0.025
               0 -2.26892803 2.35619449 0.52359878 0 0.6981317 0  0.025 0.025"
         ctrl="0 -2.26892803 -2.35619449 0.52359878 0 0.6981317 0  0.025
               0 -2.26892803 2.35619449 0.52359878 0 0.6981317 0  0.025"/>
  </keyframe>
</mujoco>
