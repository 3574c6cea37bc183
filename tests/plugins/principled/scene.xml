<?xml version="1.0"?>
<!-- principled, for tests/plugins.rs: a rough metallic square with a
     clearcoat (left) and a glossy dielectric seen at a grazing angle, with sheen and part
     specular transmission (right), tilted toward a small area light, in
     front of a grey backdrop under a dim constant sky. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>
    <integrator type="path">
        <integer name="max_depth" value="6"/>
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
            <rotate y="1" angle="-25"/>
            <translate x="-0.85" y="0" z="0"/>
        </transform>
        <bsdf type="principled">
            <rgb name="base_color" value="0.8, 0.5, 0.3"/>
            <float name="metallic" value="0.7"/>
            <float name="roughness" value="0.35"/>
            <float name="clearcoat" value="0.6"/>
            <float name="clearcoat_gloss" value="0.5"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.75"/>
            <rotate y="1" angle="-65"/>
            <translate x="0.85" y="0" z="0"/>
        </transform>
        <bsdf type="principled">
            <rgb name="base_color" value="0.3, 0.5, 0.7"/>
            <float name="roughness" value="0.25"/>
            <float name="specular" value="0.6"/>
            <float name="sheen" value="1.0"/>
            <float name="spec_trans" value="0.4"/>
        </bsdf>
    </shape>
</scene>
