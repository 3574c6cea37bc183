<?xml version="1.0"?>
<!-- Mitsuba 3's `volume` texture (branch loader6): two grids looked up at
     the shading point's world position. A tilted rectangle takes an RGB
     grid (4 x 4 x 4, trilinear, wrap_mode repeat, rotated and scaled so the
     plane cuts its voxels obliquely and tiles beyond its box); a sphere takes
     a grey one (3 x 3 x 3, nearest, placed by the box written in the file:
     use_grid_bbox). Lit by a constant environment of radiance 1, direct
     light only (max_depth 2): an unshadowed point shows its albedo.
     make_reference.py writes the grids and Mitsuba's image. -->
<scene version="3.0.0">
    <default name="res" value="48"/>
    <default name="spp" value="256"/>
    <integrator type="path">
        <integer name="max_depth" value="2"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, -3.2, 2.4" target="0, 0, 0.2" up="0, 0, 1"/>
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
    <emitter type="constant">
        <rgb name="radiance" value="1"/>
    </emitter>
    <texture type="volume" id="colours">
        <volume type="gridvolume" name="volume">
            <string name="filename" value="colours.vol"/>
            <string name="wrap_mode" value="repeat"/>
            <transform name="to_world">
                <scale value="0.9"/>
                <rotate x="0.48" y="0.6" z="0.64" angle="35"/>
                <translate x="-0.45" y="-0.4" z="-0.3"/>
            </transform>
        </volume>
    </texture>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="1.4"/>
            <rotate x="1" angle="12"/>
        </transform>
        <bsdf type="diffuse">
            <ref id="colours" name="reflectance"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.35" y="0.1" z="0.55"/>
        <float name="radius" value="0.45"/>
        <bsdf type="diffuse">
            <texture type="volume" name="reflectance">
                <volume type="gridvolume" name="volume">
                    <string name="filename" value="grey.vol"/>
                    <string name="filter_type" value="nearest"/>
                    <boolean name="use_grid_bbox" value="true"/>
                </volume>
            </texture>
        </bsdf>
    </shape>
</scene>
