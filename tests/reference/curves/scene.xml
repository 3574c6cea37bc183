<?xml version="1.0"?>
<!-- Mitsuba 3's curves (branch loader6): mitsuba-data's curve_doc.txt as a
     linearcurve and as a bsplinecurve (placed as in its docs scenes), under
     a constant environment, direct light only. make_reference.py renders
     it with Mitsuba 3.9.1. -->
<scene version="3.0.0">
    <default name="res" value="48"/>
    <default name="spp" value="256"/>
    <integrator type="path">
        <integer name="max_depth" value="2"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, -3.6, 2.2" target="0, 0, 1.3" up="0, 0, 1"/>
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
        <rgb name="radiance" value="1"/>
    </emitter>
    <shape type="linearcurve">
        <string name="filename" value="curve_doc.txt"/>
        <transform name="to_world">
            <rotate z="1" angle="225"/>
            <translate x="0" y="0" z="2"/>
            <scale x="2" y="1" z="0.5"/>
        </transform>
        <bsdf type="diffuse">
            <texture name="reflectance" type="checkerboard">
                <transform name="to_uv">
                    <scale x="2" y="10"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="bsplinecurve">
        <string name="filename" value="curve_doc.txt"/>
        <transform name="to_world">
            <rotate z="1" angle="225"/>
            <translate x="0" y="0" z="1"/>
            <scale x="4" y="1" z="1"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.25, 0.7"/>
        </bsdf>
    </shape>
</scene>
