<!-- Walker2d for es-rl: a planar biped with the dynamics of Gym's Walker2d-v2 model, written in local body frames so
     it also loads on MuJoCo versions without coordinate="global". Angles are in degrees. -->
<mujoco model="walker2d">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option integrator="RK4" timestep="0.002"/>

  <default>
    <joint armature="0.01" damping="0.1" limited="true"/>
    <!-- conaffinity 0: the limbs collide with the floor only, never with each other. -->
    <geom contype="1" conaffinity="0" condim="3" density="1000" friction="0.7 0.1 0.1"/>
  </default>

  <worldbody>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" conaffinity="1" condim="3"/>

    <!-- rootz has ref 1.25, so qpos[1] is the absolute torso height and qpos0 = (0, 1.25, 0, ...). -->
    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 0"
             armature="0" damping="0" stiffness="0" limited="false"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 0" ref="1.25"
             armature="0" damping="0" stiffness="0" limited="false"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0"
             armature="0" damping="0" stiffness="0" limited="false"/>
      <geom name="torso_geom" type="capsule" size="0.05" fromto="0 0 0.2 0 0 -0.2" friction="0.9"/>

      <!-- The two legs have the same geometry; only the feet's sliding friction differs (right 0.9, left 1.9). -->
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" size="0.05" fromto="0 0 0 0 0 -0.45" friction="0.9"/>
        <body name="leg" pos="0 0 -0.7">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0.25" range="-150 0"/>
          <geom name="leg_geom" type="capsule" size="0.04" fromto="0 0 0.25 0 0 -0.25" friction="0.9"/>
          <!-- The foot's frame sits 0.2 ahead of the ankle; its capsule runs back along x to the ankle. -->
          <body name="foot" pos="0.2 0 -0.35">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="-0.2 0 0.1" range="-45 45"/>
            <geom name="foot_geom" type="capsule" size="0.06" fromto="-0.2 0 0.1 0 0 0.1" friction="0.9"/>
          </body>
        </body>
      </body>

      <body name="thigh_left" pos="0 0 -0.2">
        <joint name="thigh_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_left_geom" type="capsule" size="0.05" fromto="0 0 0 0 0 -0.45" friction="0.9"/>
        <body name="leg_left" pos="0 0 -0.7">
          <joint name="leg_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0.25" range="-150 0"/>
          <geom name="leg_left_geom" type="capsule" size="0.04" fromto="0 0 0.25 0 0 -0.25" friction="0.9"/>
          <body name="foot_left" pos="0.2 0 -0.35">
            <joint name="foot_left_joint" type="hinge" axis="0 -1 0" pos="-0.2 0 0.1" range="-45 45"/>
            <geom name="foot_left_geom" type="capsule" size="0.06" fromto="-0.2 0 0.1 0 0 0.1" friction="1.9"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Action order = ctrl order: right thigh, leg, foot, then the same on the left. -->
  <actuator>
    <motor name="thigh_motor" joint="thigh_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="leg_motor" joint="leg_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="foot_motor" joint="foot_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="thigh_left_motor" joint="thigh_left_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="leg_left_motor" joint="leg_left_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="foot_left_motor" joint="foot_left_joint" gear="100" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
