<?xml version="1.0" encoding="utf-8"?>
<!--
  A volume caustic (Jensen and Christensen 1998): a small light above a
  glass ball (n = 1.5) that focuses it into a box of fog. The ball's
  image of the light lies inside the fog near y = 1.5 (ball lens, focal
  length nR / (2 (n - 1)) = 0.75 from its centre; the light 2.4 above it),
  below it a bright cone of focused light spreads to the floor, inside the
  ball's shadow. Everywhere else the fog glows by single scattering.

    caustica render scenes/volume-caustic.xml -o volume-caustic.png

  photonmapper (the default here) builds three maps: global, caustic and
  volume (the volume map holds the focused cone); the path-traced
  reference is `-D integrator=volpath` (the light is a small sphere rather
  than a point so that volpath can find the caustic, slowly: a camera path
  must scatter in the fog, refract twice through the ball and hit the
  light).

  Fog: homogeneous, sigma_t 0.35 per unit (optical depth 0.84 across the
  2.4-wide box), albedo 0.9, isotropic. The box's walls are null: a
  boundary without a surface.
-->
<scene version="3.0.0">
    <default name="integrator" value="photonmapper"/>
    <default name="spp" value="16"/>
    <default name="res" value="128"/>
    <integrator type="$integrator"/>
    <sensor type="perspective">
        <float name="fov" value="42"/>
        <transform name="to_world">
            <lookat origin="0, 1.7, 6.2" target="0, 1.3, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <medium type="homogeneous" id="fog">
        <rgb name="albedo" value="0.9, 0.9, 0.9"/>
        <float name="sigma_t" value="0.35"/>
        <phase type="isotropic"/>
    </medium>
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="4"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6, 0.6, 0.6"/>
        </bsdf>
    </shape>
    <shape type="rectangle" id="back">
        <transform name="to_world">
            <scale value="4"/>
            <translate y="4" z="-2.5"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.4, 0.4, 0.45"/>
        </bsdf>
    </shape>
    <shape type="cube" id="fogbox">
        <transform name="to_world">
            <scale x="1.2" y="1.0" z="1.2"/>
            <translate y="1.01"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="sphere" id="ball">
        <point name="center" x="0" y="2.6" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="dielectric">
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>
    <shape type="sphere" id="light">
        <point name="center" x="0" y="5.0" z="0"/>
        <float name="radius" value="0.08"/>
        <emitter type="area">
            <rgb name="radiance" value="1500, 1500, 1500"/>
        </emitter>
    </shape>
</scene>
