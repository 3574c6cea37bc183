<?xml version="1.0" encoding="utf-8"?>
<!-- lightpick hostile case (a): light A (radiance 10000) behind a wall, light B (10) on the camera's side;
     A reaches the visible floor only over the wall, by a bounce. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="64"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator"/>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="4, 2.5, 0" target="1, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="box"/></film>
    </sensor>
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
    <shape type="rectangle"><transform name="to_world"><scale value="4"/><rotate x="1" angle="-90"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.05, 1, 4"/><translate value="0, 1, 0"/></transform><ref id="white"/></shape>
    <shape type="rectangle"><transform name="to_world"><scale value="0.25"/><rotate x="1" angle="90"/><translate value="-2, 1.5, 0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="10000"/></emitter></shape>
    <shape type="rectangle"><transform name="to_world"><scale value="0.25"/><rotate x="1" angle="90"/><translate value="2, 1.5, 0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>
</scene>
