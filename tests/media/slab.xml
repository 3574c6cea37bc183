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
    <medium type="homogeneous" id="fog">
        <rgb name="albedo" value="0.9, 0.7, 0.5"/>
        <float name="sigma_t" value="2"/>
        <phase type="hg"><float name="g" value="0.5"/></phase>
    </medium>
    <shape type="cube">
        <transform name="to_world">
            <scale x="1.5" y="0.4" z="1.0"/>
            <translate y="0.8"/>
        </transform>
        <bsdf type="null"/>
        <ref name="interior" id="fog"/>
    </shape>
</scene>
