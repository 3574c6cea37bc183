<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="direct"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 0, 6" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="24"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="directional">
        <vector name="direction" value="0, -0.6, -0.8"/>
        <rgb name="irradiance" value="3"/>
    </emitter>
    <shape type="ply">
        <string name="filename" value="grid.ply"/>
        <transform name="to_world"><translate x="-1.05" y="0"/></transform>
        <bsdf type="diffuse">
            <texture type="mesh_attribute" name="reflectance">
                <string name="name" value="vertex_color"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="ply">
        <string name="filename" value="grid.ply"/>
        <transform name="to_world"><translate x="1.05" y="0"/></transform>
        <bsdf type="blendbsdf">
            <texture type="mesh_attribute" name="weight">
                <string name="name" value="face_weight"/>
            </texture>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.2, 0.8"/></bsdf>
        </bsdf>
    </shape>
</scene>
