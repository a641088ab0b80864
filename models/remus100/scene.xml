<mujoco model="remus100 scene">
  <include file="remus100.xml"/>

  <statistic center="0 0 0" extent="2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.05 0.2 0.35 1"/>
    <global azimuth="120" elevation="-25"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.1 0.35 0.55" rgb2="0 0.05 0.1" width="512" height="512"/>
    <texture type="2d" name="seabed" builtin="checker" mark="edge" rgb1="0.25 0.3 0.35" rgb2="0.2 0.25 0.3"
      markrgb="0.5 0.6 0.7" width="300" height="300"/>
    <material name="seabed" texture="seabed" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light pos="0 0 5" dir="0 0 -1" directional="true"/>
    <!-- A visual reference plane 1 m below the vehicle's plane; it never collides. -->
    <geom name="seabed" type="plane" pos="0 0 -1" size="0 0 0.05" material="seabed" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
