<?xml version="1.0" encoding="utf-8"?>
<!-- A sharp, slanted edge: a rotated emitting rectangle (radiance 1, 0.5, 0.25)
     partly in view on black. tests/film.rs and make_refs.py put the rfilter
     under test where the RFILTER comment is, the sensor's parameters at
     SENSOR (the camera at z = 4 looking at the origin), film parameters at
     FILM. -->
<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <!--SENSOR-->
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="32"/>
            <!--RFILTER--><!--FILM-->
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate z="1" angle="25"/>
            <translate x="0.55" y="0.35" z="0"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="1, 0.5, 0.25"/></emitter>
    </shape>
</scene>
