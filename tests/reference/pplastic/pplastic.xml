<?xml version="1.0"?>
<!-- pplastic (Mitsuba 3's polarized plastic, rendered unpolarized) for
     tests/pplastic_mitsuba.rs: a GGX sphere with Mitsuba's docs example
     colour (left), a Beckmann sphere with int_ior 1.7 (right), over a
     diffuse backdrop under a white sky and a small area light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
    <integrator type="path">
        <integer name="max_depth" value="8"/>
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
        <rgb name="radiance" value="0.8, 0.9, 1.0"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="90"/>
            <translate x="0.5" y="2.5" z="2"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="12, 11, 9"/>
        </emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <translate z="-1.2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.45, 0.4"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.6" y="0" z="0"/>
        <float name="radius" value="0.55"/>
        <bsdf type="pplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.5, 0.3, 0.6"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.6" y="0" z="0"/>
        <float name="radius" value="0.55"/>
        <bsdf type="pplastic">
            <float name="alpha" value="0.3"/>
            <float name="int_ior" value="1.7"/>
            <rgb name="diffuse_reflectance" value="0.2, 0.6, 0.3"/>
            <rgb name="specular_reflectance" value="0.9, 0.9, 0.8"/>
        </bsdf>
    </shape>
</scene>
