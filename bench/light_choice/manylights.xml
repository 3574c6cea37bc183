<?xml version="1.0" encoding="utf-8"?>
<!-- lightpick hostile case (c): one big area light (power 78% of the total) and 40 small sphere lights. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="64"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator"/>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 4, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/><rfilter type="box"/></film>
    </sensor>
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>
    <shape type="rectangle"><transform name="to_world"><scale value="4"/><rotate x="1" angle="-90"/></transform><ref id="white"/></shape>
    <shape type="rectangle"><transform name="to_world"><scale value="1"/><rotate x="1" angle="90"/><translate value="0, 2, 0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="2"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.828" y="0.3" z="1.737"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.319" y="0.3" z="-1.225"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-0.023" y="0.3" z="-0.253"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="0.758" y="0.3" z="1.444"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-2.031" y="0.3" z="-2.358"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.679" y="0.3" z="-0.336"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.311" y="0.3" z="-2.489"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-0.273" y="0.3" z="1.108"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.356" y="0.3" z="2.226"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="2.007" y="0.3" z="-2.347"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-2.373" y="0.3" z="0.207"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="2.196" y="0.3" z="-0.594"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.417" y="0.3" z="-0.389"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-2.355" y="0.3" z="-1.392"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-0.311" y="0.3" z="-0.021"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.335" y="0.3" z="-1.346"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.406" y="0.3" z="-0.202"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.051" y="0.3" z="-2.393"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.688" y="0.3" z="0.282"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="0.711" y="0.3" z="-1.57"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="2.463" y="0.3" z="1.8"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.896" y="0.3" z="-0.837"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.107" y="0.3" z="1.056"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="2.182" y="0.3" z="-0.389"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.65" y="0.3" z="0.852"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-0.983" y="0.3" z="0.438"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.912" y="0.3" z="1.731"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="0.026" y="0.3" z="0.445"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-2.327" y="0.3" z="-1.286"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.487" y="0.3" z="-0.428"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-1.635" y="0.3" z="0.244"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="1.015" y="0.3" z="0.872"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-0.626" y="0.3" z="-0.305"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="0.042" y="0.3" z="1.392"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="0.105" y="0.3" z="-0.534"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-0.052" y="0.3" z="-2.352"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-2.283" y="0.3" z="1.017"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="2.416" y="0.3" z="0.466"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="-0.532" y="0.3" z="-1.648"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
    <shape type="sphere"><point name="center" x="0.011" y="0.3" z="2.41"/><float name="radius" value="0.03"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
</scene>
