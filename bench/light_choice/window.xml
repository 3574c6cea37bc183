<?xml version="1.0" encoding="utf-8"?>
<!-- lightpick hostile case (b): a closed room [-1,1]^3 with a window in the +x wall; outside a
     directional sun and a constant sky, inside a small sphere lamp. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="64"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator"/>
    <sensor type="perspective">
        <float name="fov" value="75"/>
        <transform name="to_world"><lookat origin="0, 0, 0.9" target="-0.2, -0.3, -1" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="box"/></film>
    </sensor>
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
    <shape type="cube"><transform name="to_world"><scale value="1.1, 0.05, 1.1"/><translate value="0, -1.05, 0"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="1.1, 0.05, 1.1"/><translate value="0, 1.05, 0"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="1.1, 1.1, 0.05"/><translate value="0, 0, -1.05"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="1.1, 1.1, 0.05"/><translate value="0, 0, 1.05"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.05, 1.1, 1.1"/><translate value="-1.05, 0, 0"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.05, 0.6, 1.1"/><translate value="1.05, -0.5, 0"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.05, 0.2, 1.1"/><translate value="1.05, 0.9, 0"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.05, 0.3, 0.3"/><translate value="1.05, 0.4, -0.8"/></transform><ref id="white"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.05, 0.3, 0.4"/><translate value="1.05, 0.4, 0.7"/></transform><ref id="white"/></shape>
    <emitter type="directional"><vector name="direction" x="-1" y="-0.6" z="0.1"/><rgb name="irradiance" value="20"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
    <shape type="sphere"><point name="center" x="-0.6" y="0.6" z="-0.6"/><float name="radius" value="0.05"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="50"/></emitter></shape>
</scene>
