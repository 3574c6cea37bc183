<scene version="3.0.0">
    <!-- A textured spot on a diffuse floor and wall (tests/projector_mitsuba.rs;
         reference made by make_reference.py). -->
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

    <emitter type="spot">
        <rgb name="intensity" value="6"/>
        <float name="cutoff_angle" value="35"/>
        <float name="beam_width" value="25"/>
        <transform name="to_world">
            <lookat origin="0.7, -0.9, 2.0" target="-0.1, 0.4, 0.0" up="0, 0, 1"/>
        </transform>
        <texture type="bitmap" name="texture">
            <string name="filename" value="pattern.png"/>
        </texture>
    </emitter>
</scene>
