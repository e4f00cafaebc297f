<mujoco>
  <body name="base_link">
    <body name="upper" pos="0 0 0.3">
      <joint name="shoulder" type="hinge" axis="0 1 0" range="-2 2"/>
      <inertial pos="0.2 0 0" mass="3" diaginertia="0.01 0.05 0.05"/>
      <body name="fore" pos="0.4 0 0">
        <joint name="elbow" type="hinge" axis="0 1 0" range="-2.5 2.5"/>
        <inertial pos="0.15 0 0" mass="1.5" diaginertia="0.005 0.02 0.02"/>
        <include file="hand.xml"/>
      </body>
    </body>
  </body>
</mujoco>
