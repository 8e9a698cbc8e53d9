<!-- Placeholder blimp: envelope only. Replaced by the full vehicle model
     (issue: the blimp under MuJoCo). -->
<mujoco model="blimp-placeholder">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 -9.80665" density="1.2041"/>
  <worldbody>
    <body name="hull" pos="0 0 100">
      <freejoint name="root"/>
      <geom name="envelope" type="ellipsoid" size="2.5 1 1" mass="11.3"/>
    </body>
  </worldbody>
</mujoco>
