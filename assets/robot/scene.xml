<!--
  Standalone viewing scene for the wiregrasp arm: includes arm.xml and adds floor, light, sky and
  a test ground wire (capsule, radius 0.008, along world x) 0.20 m above the hand-eye camera in
  the "home" keyframe (camera at z = 0.5627, wire axis at z = 0.7627).
-->
<mujoco model="wiregrasp_arm_scene">
  <include file="arm.xml"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <statistic center="0 0 0.45" extent="1.0"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20" offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.2 0.4" width="512"
             height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
              reflectance="0.2"/>
    <material name="wire" rgba="0.45 0.45 0.47 1" specular="0.6" shininess="0.6"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"/>
    <body name="wire" pos="0 0 0.7626678">
      <geom name="wire_geom" type="capsule" size="0.008" fromto="-1 0 0 1 0 0" material="wire"/>
    </body>
  </worldbody>
</mujoco>
