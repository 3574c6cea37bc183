<scene version="3.0.0">
    <!-- A textured and a constant projector on a diffuse floor and wall
         (tests/projector_mitsuba.rs; reference made by make_reference.py). -->
    <default name="res" value="48"/>
    <default name="spp" value="64"/>
    <default name="integrator" value="direct"/>
    <integrator type="$integrator"/>

    <sensor type="perspective">
        <float name="fov" value="55"/>
        <transform name="to_world">
            <lookat origin="0, -2.6, 2.2" target="0, 0, 0.4" up="0, 0, 1"/>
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
        <rgb name="reflectance" value="0.7"/>
    </bsdf>

    <!-- floor z = 0 and a back wall y = 1.2 -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1.6"/>
        </transform>
        <ref id="grey"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1.6"/>
            <rotate x="1" angle="90"/>
            <translate value="0, 1.2, 1.6"/>
        </transform>
        <ref id="grey"/>
    </shape>

    <!-- Off-axis, textured, fov along y over an 8x6 image. -->
    <emitter type="projector">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="y"/>
        <float name="scale" value="2.5"/>
        <transform name="to_world">
            <lookat origin="0.9, -1.0, 2.4" target="-0.2, 0.3, 0.0" up="0, 0, 1"/>
        </transform>
        <texture type="bitmap" name="irradiance">
            <string name="filename" value="pattern.png"/>
        </texture>
    </emitter>

    <!-- Constant irradiance, field of view from a focal length, onto the wall. -->
    <emitter type="projector">
        <string name="focal_length" value="70mm"/>
        <rgb name="irradiance" value="0.3, 0.5, 0.2"/>
        <transform name="to_world">
            <lookat origin="-0.8, -1.5, 1.0" target="-0.3, 1.2, 1.2" up="0, 0, 1"/>
        </transform>
    </emitter>
</scene>
