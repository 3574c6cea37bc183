<scene version="3.0.0">
    <!-- A principledthin sheet (every lobe on) between a light behind it and
         a light in front, over a grey floor (tests/principledthin_mitsuba.rs;
         reference made by make_reference.py). -->
    <default name="res" value="48"/>
    <default name="spp" value="64"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="0, -3.0, 1.6" target="0, 0, 0.6" up="0, 0, 1"/>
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

    <bsdf type="diffuse" id="grey">
        <rgb name="reflectance" value="0.6"/>
    </bsdf>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
        </transform>
        <ref id="grey"/>
    </shape>

    <!-- The sheet: upright, turned 25 degrees about z, anisotropic along
         its u. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.8" y="0.6"/>
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="25"/>
            <translate value="0, 0, 0.75"/>
        </transform>
        <bsdf type="principledthin">
            <rgb name="base_color" value="0.8, 0.5, 0.3"/>
            <float name="roughness" value="0.35"/>
            <float name="anisotropic" value="0.5"/>
            <float name="spec_trans" value="0.5"/>
            <float name="spec_tint" value="0.3"/>
            <float name="sheen" value="0.6"/>
            <float name="sheen_tint" value="0.4"/>
            <float name="flatness" value="0.3"/>
            <float name="diff_trans" value="0.9"/>
            <float name="eta" value="1.4"/>
        </bsdf>
    </shape>

    <!-- Behind the sheet (seen through it) and in front, above the camera. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="90"/>
            <translate value="0.3, 1.6, 1.0"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="6, 6, 5"/>
        </emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.4"/>
            <rotate x="1" angle="-60"/>
            <translate value="-0.8, -1.8, 2.4"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="4, 5, 6"/>
        </emitter>
    </shape>
</scene>
