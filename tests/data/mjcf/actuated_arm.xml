<!-- A three-joint arm with actuators of three kinds, default classes and drive data
     (tests/test_descriptions.py; written for the tests, public domain). -->
<mujoco model="actuated_arm">
  <compiler angle="radian"/>
  <default>
    <joint damping="0.3" armature="0.02"/>
    <motor ctrlrange="-1 1"/>
    <default class="wrist">
      <joint damping="0.05" frictionloss="0.2" armature="0.01"/>
      <motor gear="4"/>
    </default>
  </default>
  <worldbody>
    <body name="base_link">
      <body name="upper" pos="0 0 0.3">
        <joint name="shoulder" type="hinge" axis="0 1 0" range="-2 2"/>
        <inertial pos="0.2 0 0" mass="3" diaginertia="0.01 0.05 0.05"/>
        <body name="fore" pos="0.4 0 0">
          <joint name="elbow" type="hinge" axis="0 1 0" range="-2.5 2.5"/>
          <inertial pos="0.15 0 0" mass="1.5" diaginertia="0.005 0.02 0.02"/>
          <body name="hand" pos="0.3 0 0" childclass="wrist">
            <joint name="wrist" type="hinge" axis="1 0 0" range="-3 3"/>
            <inertial pos="0.05 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
            <site name="tcp" pos="0.1 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m_shoulder" joint="shoulder" gear="100" ctrlrange="-0.6 0.6"/>
    <general name="g_elbow" joint="elbow" gainprm="40" ctrlrange="-1 1" forcerange="-30 30"/>
    <position name="p_wrist" joint="wrist" kp="50" forcerange="-6 8"/>
  </actuator>
</mujoco>
