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
    <shape type="sphere">
        <point name="center" x="0" y="0.9" z="0"/>
        <float name="radius" value="0.9"/>
        <bsdf type="dielectric"><float name="int_ior" value="1.33"/><float name="ext_ior" value="1.0"/></bsdf>
        <medium type="homogeneous" name="interior">
            <rgb name="albedo" value="0.95, 0.8, 0.6"/>
            <float name="sigma_t" value="1.5"/>
        </medium>
    </shape>
</scene>
