<mujoco>
  <body name="hand" pos="0.3 0 0" childclass="wrist">
    <joint name="wrist" type="hinge" axis="1 0 0" range="-3 3"/>
    <inertial pos="0.05 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
    <site name="tcp" pos="0.1 0 0"/>
  </body>
</mujoco>
