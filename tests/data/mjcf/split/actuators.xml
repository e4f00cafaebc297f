<mujoco>
  <actuator>
    <motor name="m_shoulder" joint="shoulder" gear="100" ctrlrange="-0.6 0.6"/>
    <general name="g_elbow" joint="elbow" gainprm="40" ctrlrange="-1 1" forcerange="-30 30"/>
    <position name="p_wrist" joint="wrist" kp="50" forcerange="-6 8"/>
  </actuator>
</mujoco>
