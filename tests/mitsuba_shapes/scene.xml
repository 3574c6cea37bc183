<!-- Cylinder, shapegroup/instance, checkerboard with to_uv and a bitmap with
     filter_type, wrap_mode and to_uv, lit by a constant environment: the
     scene of tests/mitsuba_shapes.rs (rendered by caustica and by
     Mitsuba 3.9.1 with make_reference.py). -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0, 2.5, 6" target="0, 0.3, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm">
            <integer name="width" value="64"/><integer name="height" value="64"/>
            <rfilter type="box"/>
        </film>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="1"/></emitter>

    <bsdf type="diffuse" id="floor">
        <texture type="checkerboard" name="reflectance">
            <rgb name="color0" value="0.8, 0.8, 0.8"/>
            <rgb name="color1" value="0.1, 0.2, 0.5"/>
            <transform name="to_uv"><scale x="4" y="3"/><rotate z="1" angle="20"/><translate x="0.1"/></transform>
        </texture>
    </bsdf>
    <bsdf type="twosided" id="tube">
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="tex4x3.png"/>
                <string name="filter_type" value="nearest"/>
                <string name="wrap_mode" value="mirror"/>
                <transform name="to_uv"><scale x="2" y="1.5"/></transform>
            </texture>
        </bsdf>
    </bsdf>
    <bsdf type="diffuse" id="ball">
        <texture type="bitmap" name="reflectance">
            <string name="filename" value="tex4x3.png"/>
            <string name="wrap_mode" value="clamp"/>
            <boolean name="raw" value="true"/>
        </texture>
    </bsdf>

    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <ref id="floor"/>
    </shape>
    <shape type="cylinder">
        <point name="p0" x="-1.2" y="0" z="-0.5"/>
        <point name="p1" x="-1.0" y="1.5" z="-0.8"/>
        <float name="radius" value="0.35"/>
        <ref id="tube"/>
    </shape>

    <shape type="shapegroup" id="post">
        <shape type="sphere">
            <point name="center" x="0" y="0.9" z="0"/><float name="radius" value="0.3"/>
            <ref id="ball"/>
        </shape>
        <shape type="cylinder">
            <point name="p0" x="0" y="0" z="0"/><point name="p1" x="0" y="0.6" z="0"/>
            <float name="radius" value="0.12"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.2"/></bsdf>
        </shape>
    </shape>
    <shape type="instance">
        <ref id="post"/>
        <transform name="to_world"><translate x="0.6" z="0.4"/></transform>
    </shape>
    <shape type="instance">
        <ref id="post"/>
        <transform name="to_world"><rotate y="1" angle="40"/><scale value="1.3"/><translate x="1.6" z="-0.6"/></transform>
    </shape>
</scene>
