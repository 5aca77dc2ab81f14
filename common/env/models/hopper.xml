<!-- Hopper for es-rl: a one-legged planar hopper with the dynamics of Gym's Hopper-v2 model, written in local
     body frames so it also loads on MuJoCo versions without coordinate="global". Angles are in degrees. -->
<mujoco model="hopper">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option integrator="RK4" timestep="0.002"/>

  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom contype="1" conaffinity="1" condim="1" margin="0.001" solimp="0.8 0.8 0.01" solref="0.02 1"/>
    <motor ctrllimited="true" ctrlrange="-0.4 0.4"/>
  </default>

  <worldbody>
    <geom name="floor" type="plane" pos="0 0 0" size="20 20 0.125" condim="3"/>

    <!-- rootz has ref 1.25, so qpos[1] is the absolute torso height and qpos0 = (0, 1.25, 0, 0, 0, 0). -->
    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 0"
             armature="0" damping="0" stiffness="0" limited="false"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 0" ref="1.25"
             armature="0" damping="0" stiffness="0" limited="false"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0"
             armature="0" damping="0" stiffness="0" limited="false"/>
      <geom name="torso_geom" type="capsule" size="0.05" fromto="0 0 0.2 0 0 -0.2" friction="0.9"/>

      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" size="0.05" fromto="0 0 0 0 0 -0.45" friction="0.9"/>

        <body name="leg" pos="0 0 -0.7">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0.25" range="-150 0"/>
          <geom name="leg_geom" type="capsule" size="0.04" fromto="0 0 0.25 0 0 -0.25" friction="0.9"/>

          <!-- The foot's frame sits 0.13 ahead of the ankle; its capsule runs along x from heel to toe. -->
          <body name="foot" pos="0.13 0 -0.35">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="-0.13 0 0.1" range="-45 45"/>
            <geom name="foot_geom" type="capsule" size="0.06" fromto="-0.26 0 0.1 0.13 0 0.1" friction="2.0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Action order = ctrl order: thigh, leg, foot. -->
  <actuator>
    <motor name="thigh_motor" joint="thigh_joint" gear="200" ctrlrange="-1 1"/>
    <motor name="leg_motor" joint="leg_joint" gear="200" ctrlrange="-1 1"/>
    <motor name="foot_motor" joint="foot_joint" gear="200" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
