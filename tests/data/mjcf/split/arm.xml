<!-- tests/data/mjcf/actuated_arm.xml split into files as the Menagerie's and robosuite's
     models are (tests/test_mjcf_includes.py; written for the tests, public domain): the
     defaults and the actuators in files of their own, the arm's bodies in parts/, the hand
     nested in those (found beside the including file, as MuJoCo finds it). -->
<mujoco model="actuated_arm">
  <compiler angle="radian"/>
  <include file="defaults.xml"/>
  <worldbody>
    <include file="parts/arm_bodies.xml"/>
  </worldbody>
  <include file="actuators.xml"/>
</mujoco>
