<?xml version="1.0"?>
<!-- normalmap (left) and bumpmap (right), for tests/plugins.rs: two diffuse
     squares tilted toward a small area light, one shaded through the
     tangent-space normal map normals.exr, the other through the height
     field height.exr (both made by make_map.py), in front of a grey
     backdrop under a dim constant sky. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>
    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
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
    <emitter type="constant">
        <rgb name="radiance" value="0.1, 0.11, 0.12"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate y="1" angle="60"/>
            <rotate x="1" angle="45"/>
            <translate x="-2.2" y="2.2" z="2.0"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="20, 19, 17"/>
        </emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <translate z="-1.5"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.3, 0.3, 0.3"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.75"/>
            <rotate y="1" angle="-15"/>
            <translate x="-0.85" y="0" z="0"/>
        </transform>
        <bsdf type="normalmap">
            <texture name="normalmap" type="bitmap">
                <boolean name="raw" value="true"/>
                <string name="filename" value="normals.exr"/>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.7, 0.6, 0.5"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.75"/>
            <rotate y="1" angle="-15"/>
            <translate x="0.85" y="0" z="0"/>
        </transform>
        <bsdf type="bumpmap">
            <texture type="bitmap">
                <boolean name="raw" value="true"/>
                <string name="filename" value="height.exr"/>
            </texture>
            <float name="scale" value="0.3"/>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.5, 0.6, 0.7"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
