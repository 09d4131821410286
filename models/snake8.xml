<!-- 8-joint snake-like modular robot: 4 two-joint modules (male + female pitch joint), 9 box links.
     Every parameter is explained in models/README.md. Angles in radians. -->
<mujoco model="snake8">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="Euler"/>
  <size njmax="200" nconmax="100"/>

  <default>
    <joint type="hinge" axis="0 1 0" limited="true" range="-1.5708 1.5708" damping="0.01" armature="0.002"/>
    <geom type="box" size="0.03 0.0325 0.0325" mass="0.05" contype="1" conaffinity="0" condim="3"
          friction="1 0.005 0.0001" rgba="0.85 0.45 0.1 1"/>
    <position kp="3" ctrllimited="true" ctrlrange="-1.5708 1.5708" forcelimited="true" forcerange="-0.52 0.52"/>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="20 20 0.1" contype="0" conaffinity="1" rgba="0.8 0.8 0.8 1"/>
    <body name="link_1" pos="0 0 0.0325">
      <freejoint name="base"/>
      <geom name="shell_1"/>
      <body name="link_2" pos="-0.065 0 0">
        <joint name="joint_1" pos="0.0325 0 0"/>
        <geom name="shell_2"/>
        <body name="link_3" pos="-0.065 0 0">
          <joint name="joint_2" pos="0.0325 0 0"/>
          <geom name="shell_3"/>
          <body name="link_4" pos="-0.065 0 0">
            <joint name="joint_3" pos="0.0325 0 0"/>
            <geom name="shell_4"/>
            <body name="link_5" pos="-0.065 0 0">
              <joint name="joint_4" pos="0.0325 0 0"/>
              <geom name="shell_5"/>
              <body name="link_6" pos="-0.065 0 0">
                <joint name="joint_5" pos="0.0325 0 0"/>
                <geom name="shell_6"/>
                <body name="link_7" pos="-0.065 0 0">
                  <joint name="joint_6" pos="0.0325 0 0"/>
                  <geom name="shell_7"/>
                  <body name="link_8" pos="-0.065 0 0">
                    <joint name="joint_7" pos="0.0325 0 0"/>
                    <geom name="shell_8"/>
                    <body name="link_9" pos="-0.065 0 0">
                      <joint name="joint_8" pos="0.0325 0 0"/>
                      <geom name="shell_9"/>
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

  <actuator>
    <position name="servo_1" joint="joint_1"/>
    <position name="servo_2" joint="joint_2"/>
    <position name="servo_3" joint="joint_3"/>
    <position name="servo_4" joint="joint_4"/>
    <position name="servo_5" joint="joint_5"/>
    <position name="servo_6" joint="joint_6"/>
    <position name="servo_7" joint="joint_7"/>
    <position name="servo_8" joint="joint_8"/>
  </actuator>
</mujoco>
