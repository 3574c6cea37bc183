<?xml version="1.0"?>
<!-- The BSDFs of issue 9 side by side, for tests/bsdfs_mitsuba.rs:
     roughplastic, roughdielectric, blendbsdf (top row), thindielectric,
     an invisible null sphere, and mask (bottom row), in front of a diffuse
     backdrop under a white sky and a small spot of area light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>
    <integrator type="path">
        <integer name="max_depth" value="12"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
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
        <point name="center" x="-1.05" y="0.55" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
            <rgb name="diffuse_reflectance" value="0.8, 0.25, 0.15"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0.55" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="roughdielectric">
            <float name="alpha" value="0.15"/>
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.05" y="0.55" z="0"/>
        <float name="radius" value="0.45"/>
        <bsdf type="blendbsdf">
            <float name="weight" value="0.4"/>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.2, 0.6, 0.3"/>
            </bsdf>
            <bsdf type="roughconductor">
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.1"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.4"/>
            <rotate y="1" angle="30"/>
            <translate x="-1.05" y="-0.6" z="0"/>
        </transform>
        <bsdf type="thindielectric">
            <float name="int_ior" value="1.7"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="-0.6" z="0.5"/>
        <float name="radius" value="0.45"/>
        <bsdf type="null"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.4"/>
            <rotate y="1" angle="-30"/>
            <translate x="1.05" y="-0.6" z="0"/>
        </transform>
        <bsdf type="mask">
            <float name="opacity" value="0.4"/>
            <bsdf type="twosided">
                <bsdf type="diffuse">
                    <rgb name="reflectance" value="0.9, 0.85, 0.1"/>
                </bsdf>
            </bsdf>
        </bsdf>
    </shape>
</scene>
