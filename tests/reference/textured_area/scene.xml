<scene version="3.0.0">
    <!-- Textured area emitters (tests/coverage_loader5.rs; reference made by
         make_reference.py): a bitmap on a tilted rectangle, a checkerboard
         on an analytic sphere and on a cube (a mesh whose faces have their
         own uvs), over a grey floor and a back wall. -->
    <default name="res" value="48"/>
    <default name="spp" value="64"/>
    <default name="integrator" value="path"/>
    <!-- Direct light only: Mitsuba's reference is its `direct` integrator
         with BSDF samples alone (make_reference.py), which finds the
         emitters by hitting them and so does not depend on how an emitter
         samples its own texture. -->
    <integrator type="$integrator">
        <integer name="max_depth" value="2"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="55"/>
        <transform name="to_world">
            <lookat origin="0, -3.2, 1.8" target="0, 0, 0.5" up="0, 0, 1"/>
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
    <!-- Checkerboard colours are reflectances in Mitsuba (at most 1). -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <rotate x="1" angle="90"/>
            <translate value="0, 1.5, 1.5"/>
        </transform>
        <ref id="grey"/>
    </shape>

    <!-- A bitmap (4x3 texels, sRGB) on a rectangle facing the camera and
         the floor. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.6" y="0.45"/>
            <rotate x="1" angle="60"/>
            <translate value="-0.8, 0.3, 1.1"/>
        </transform>
        <ref id="grey"/>
        <emitter type="area">
            <texture type="bitmap" name="radiance">
                <string name="filename" value="../../textures/tex4x3.png"/>
                <string name="filter_type" value="nearest"/>
            </texture>
        </emitter>
    </shape>

    <!-- A checkerboard on a sphere (uv from its object frame). -->
    <shape type="sphere">
        <point name="center" value="0.7, 0.2, 0.45"/>
        <float name="radius" value="0.35"/>
        <ref id="grey"/>
        <emitter type="area">
            <texture type="checkerboard" name="radiance">
                <rgb name="color0" value="1, 0.6, 0.15"/>
                <rgb name="color1" value="0.05, 0.2, 0.9"/>
                <transform name="to_uv">
                    <scale x="4" y="2"/>
                </transform>
            </texture>
        </emitter>
    </shape>

    <!-- A checkerboard on a cube's six faces. All six share the uv square,
         so Mitsuba 3.9.1's `path`, which samples a textured emitter in uv
         and maps the uv back to one point of the shape, misses five of them
         in its light samples: its image is 19% darker here than its own
         BSDF-sampled `direct` (and caustica's), which are within 0.3%. -->
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.18"/>
            <rotate z="1" angle="30"/>
            <translate value="0.0, -0.6, 0.18"/>
        </transform>
        <ref id="grey"/>
        <emitter type="area">
            <texture type="checkerboard" name="radiance">
                <rgb name="color0" value="1, 1, 1"/>
                <rgb name="color1" value="0.5, 0.1, 0.05"/>
                <transform name="to_uv">
                    <scale x="2" y="2"/>
                </transform>
            </texture>
        </emitter>
    </shape>
</scene>
