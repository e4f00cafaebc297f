<!-- Two joints coupled by a tendon: refused (written for the tests, public domain). -->
<mujoco model="tendon_arm">
  <worldbody>
    <body name="a"><joint name="j1" axis="0 1 0"/><inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <body name="b" pos="0.4 0 0"><joint name="j2" axis="0 1 0"/><inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.01 0.01"/></body>
    </body>
  </worldbody>
  <tendon><fixed name="coupling"><joint joint="j1" coef="1"/><joint joint="j2" coef="-1"/></fixed></tendon>
  <actuator><motor joint="j1" ctrlrange="-5 5"/><motor joint="j2" ctrlrange="-5 5"/></actuator>
</mujoco>
