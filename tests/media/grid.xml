<scene version="3.0.0">
    <integrator type="volpath">
        <integer name="max_depth" value="-1"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.5, 6" target="0, 0.6, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="64"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="5"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.8"/>
            <rotate x="1" angle="90"/>
            <translate x="0.5" y="3.5" z="0.5"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="12, 12, 12"/></emitter>
    </shape>
    <medium type="heterogeneous" id="smoke">
        <volume type="gridvolume" name="sigma_t">
            <string name="filename" value="blob.vol"/>
            <transform name="to_world">
                <scale value="2"/>
                <translate x="-1" y="0.1" z="-1"/>
            </transform>
        </volume>
        <rgb name="albedo" value="0.8, 0.8, 0.8"/>
        <float name="scale" value="4"/>
    </medium>
    <shape type="cube">
        <transform name="to_world">
            <translate y="1.1"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="smoke"/>
    </shape>
</scene>
