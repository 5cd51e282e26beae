<!-- A three-joint arm written for pidga's tests in the style of MuJoCo Menagerie's arms:
     default classes (nested), fullinertia and diaginertia, joint armature, damping and
     frictionloss, <general> actuators with force ranges, a "home" keyframe, no meshes. -->
<mujoco model="menagerie_style_arm">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default>
    <default class="arm">
      <joint axis="0 0 1" armature="0.1" damping="1" range="-2.9 2.9"/>
      <general gaintype="fixed" biastype="affine" gainprm="4500" biasprm="0 -4500 -450" forcerange="-87 87"/>
      <geom type="capsule" size="0.04" contype="0" conaffinity="0"/>
      <default class="wrist">
        <joint armature="0.02" damping="0.2" range="-3.0 3.0"/>
        <general gainprm="500" biasprm="0 -500 -50" forcerange="-12 12"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.05" childclass="arm">
      <body name="link1" pos="0 0 0.3">
        <joint name="joint1"/>
        <inertial pos="0.0 -0.01 0.1" mass="3.0" fullinertia="0.03 0.028 0.01 0.0005 -0.0002 0.0004"/>
        <geom fromto="0 0 0 0 0 0.2"/>
        <body name="link2" pos="0 0 0.2" quat="0.7071068 0.7071068 0 0">
          <joint name="joint2"/>
          <inertial pos="0.18 0.0 0.0" mass="2.0" diaginertia="0.004 0.02 0.02"/>
          <geom fromto="0 0 0 0.35 0 0"/>
          <body name="link3" pos="0.35 0 0">
            <joint name="joint3" class="wrist"/>
            <inertial pos="0.08 0.01 0.0" mass="0.7" fullinertia="0.001 0.003 0.003 0.0001 0 0"/>
            <geom fromto="0 0 0 0.15 0 0" size="0.03"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="actuator1" joint="joint1" class="arm"/>
    <general name="actuator2" joint="joint2" class="arm"/>
    <general name="actuator3" joint="joint3" class="wrist"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0.2 -0.6 0.9" ctrl="0.2 -0.6 0.9"/>
  </keyframe>
</mujoco>
