<?xml version="1.0" encoding="utf-8"?>
<!--
  The Cornell box of Jensen's photon-mapping images (the seed's slides
  69-72): the room of cornell-box.xml without its two boxes, with a mirror
  sphere (conductor, back left) and a glass sphere (dielectric, IOR 1.5,
  front right) on the floor, radius 0.33 each. The light leaves diffuse
  surfaces (the global map: colour bleeding, indirect light) and reaches
  the floor through the glass (the caustic map: the bright spot beside the
  glass sphere) and off the mirror, so both maps are built.

    caustica render scenes/cornell-both-maps.xml -o cornell-both-maps.png

  Settings (slide 69: 100000 photons, 50 in the radiance estimate):
  photonmapper, 100000 global photons, global_lookup 50, 50000 caustic
  photons, caustic_lookup 50, max_radius 0.15 (caustic lookups up to
  0.075), 64 gather rays; 256 x 256, 16 spp. Override with -D spp=...
  -D res=..., or -P name=value.
-->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="256"/>
    <integrator type="path"/>

    <sensor type="perspective">
        <string name="fov_axis" value="smaller"/>
        <float name="fov" value="39.3077"/>
        <float name="near_clip" value="0.001"/>
        <float name="far_clip" value="100"/>
        <transform name="to_world">
            <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/>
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

    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.725, 0.71, 0.68"/>
    </bsdf>
    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="0.63, 0.065, 0.05"/>
    </bsdf>
    <bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.14, 0.45, 0.091"/>
    </bsdf>

    <!-- Floor, y = -1, normal +y. -->
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <translate y="-1"/>
        </transform>
        <ref id="white"/>
    </shape>

    <!-- Ceiling, y = +1, normal -y. -->
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate y="1"/>
        </transform>
        <ref id="white"/>
    </shape>

    <!-- Back wall, z = -1, normal +z. -->
    <shape type="rectangle" id="back">
        <transform name="to_world">
            <translate z="-1"/>
        </transform>
        <ref id="white"/>
    </shape>

    <!-- Left wall (red), x = -1, normal +x. -->
    <shape type="rectangle" id="left">
        <transform name="to_world">
            <rotate y="1" angle="90"/>
            <translate x="-1"/>
        </transform>
        <ref id="red"/>
    </shape>

    <!-- Right wall (green), x = +1, normal -x. -->
    <shape type="rectangle" id="right">
        <transform name="to_world">
            <rotate y="1" angle="-90"/>
            <translate x="1"/>
        </transform>
        <ref id="green"/>
    </shape>

    <!-- Mirror sphere, back left, resting on the floor. -->
    <shape type="sphere" id="mirror_sphere">
        <point name="center" x="-0.42" y="-0.67" z="-0.3"/>
        <float name="radius" value="0.33"/>
        <bsdf type="conductor"/>
    </shape>

    <!-- Glass sphere, front right, resting on the floor. -->
    <shape type="sphere" id="glass_sphere">
        <point name="center" x="0.42" y="-0.67" z="0.3"/>
        <float name="radius" value="0.33"/>
        <bsdf type="dielectric">
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>

    <!-- Light: 0.5 x 0.4 rectangle at y = 0.99, facing down (+z -> -y). -->
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale x="0.25" y="0.2"/>
            <rotate x="1" angle="90"/>
            <translate y="0.99"/>
        </transform>
        <ref id="white"/>
        <emitter type="area">
            <rgb name="radiance" value="17, 12, 4"/>
        </emitter>
    </shape>
</scene>
