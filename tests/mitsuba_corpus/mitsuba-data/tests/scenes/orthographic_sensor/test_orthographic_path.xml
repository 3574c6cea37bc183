<scene version='2.0.0'>

    <default name="spp" value="16"/>
    <default name="integrator" value="path"/>

    <integrator type="moment">
        <integrator type='$integrator'>
            <integer name="max_depth" value="2"/>
        </integrator>
    </integrator>

    <sensor type="orthographic">
        <float name="near_clip" value="1"/>
        <float name="far_clip" value="1000"/>
        <transform name="to_world">
            <scale x="1.5" y="1.5"/>
            <lookat target="0, 0, 1" origin="-5, 0, 3" up="0, 0, 1"/>
        </transform>
        <film type="hdrfilm">
            <rfilter type="box"/>
            <integer name="width" value="200"/>
            <integer name="height" value="120"/>
            <string name="pixel_format" value="rgb"/>
            <string name="component_format" value="float32"/>
        </film>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
    </sensor>

    <emitter type="constant"/>

    <bsdf type="diffuse" id="object_bsdf">
        <texture name="reflectance" type="checkerboard">
            <transform name="to_uv">
                <scale x="5" y="5" />
            </transform>
        </texture>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world">
            <translate x="0" y="0" z="1.0"/>
        </transform>
        <ref id="object_bsdf"/>
    </shape>
    
</scene>
