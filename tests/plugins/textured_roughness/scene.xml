<?xml version="1.0"?>
<!-- Textured roughness, for tests/plugins.rs: a roughconductor with
     Mitsuba's carbon-fibre checkerboards for alpha_u/alpha_v (left) and a
     roughdielectric with a checkerboard alpha (right), tilted toward an
     area light, in front of a checkered diffuse backdrop. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>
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
        <rgb name="radiance" value="0.2, 0.22, 0.25"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate x="1" angle="90"/>
            <translate x="0" y="2.6" z="2.2"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="14, 13, 11"/>
        </emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <translate z="-1.5"/>
        </transform>
        <bsdf type="diffuse">
            <texture name="reflectance" type="checkerboard">
                <transform name="to_uv">
                    <scale x="6" y="6"/>
                </transform>
                <rgb name="color0" value="0.7, 0.6, 0.5"/>
                <rgb name="color1" value="0.1, 0.15, 0.2"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.75"/>
            <rotate x="1" angle="-35"/>
            <translate x="-0.85" y="0" z="0"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <texture name="alpha_u" type="checkerboard">
                <transform name="to_uv">
                    <scale x="2" y="2"/>
                </transform>
                <float name="color0" value="0.05"/>
                <float name="color1" value="0.3"/>
            </texture>
            <texture name="alpha_v" type="checkerboard">
                <transform name="to_uv">
                    <scale x="2" y="2"/>
                </transform>
                <float name="color0" value="0.3"/>
                <float name="color1" value="0.05"/>
            </texture>
            <string name="material" value="Au"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.75"/>
            <rotate x="1" angle="-20"/>
            <translate x="0.85" y="0" z="0.5"/>
        </transform>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <texture name="alpha" type="checkerboard">
                <transform name="to_uv">
                    <scale x="2" y="2"/>
                </transform>
                <float name="color0" value="0.01"/>
                <float name="color1" value="0.35"/>
            </texture>
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>
</scene>
