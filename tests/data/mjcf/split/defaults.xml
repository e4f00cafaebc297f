<mujoco>
  <default>
    <joint damping="0.3" armature="0.02"/>
    <motor ctrlrange="-1 1"/>
    <default class="wrist">
      <joint damping="0.05" frictionloss="0.2" armature="0.01"/>
      <motor gear="4"/>
    </default>
  </default>
</mujoco>
