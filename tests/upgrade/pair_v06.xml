<?xml version="1.0" encoding="utf-8"?>
<!-- A Mitsuba 0.6 scene of this project's own, in the names Bitterli's
     scene.xml downloads use; pair_v3.xml is the same scene written for
     Mitsuba 3 by hand. tests/upgrade_v06.rs renders both. -->
<scene version="0.6.0">
	<integrator type="path">
		<integer name="maxDepth" value="5"/>
		<integer name="rrDepth" value="3"/>
		<boolean name="hideEmitters" value="false"/>
	</integrator>
	<sensor type="perspective">
		<float name="fov" value="50"/>
		<string name="fovAxis" value="x"/>
		<float name="nearClip" value="0.01"/>
		<float name="farClip" value="100"/>
		<transform name="toWorld">
			<lookat origin="0, 1, 4" target="0, 0.3, 0" up="0, 1, 0"/>
		</transform>
		<sampler type="independent">
			<integer name="sampleCount" value="16"/>
		</sampler>
		<film type="hdrfilm">
			<integer name="width" value="24"/>
			<integer name="height" value="16"/>
			<string name="fileFormat" value="openexr"/>
			<string name="pixelFormat" value="rgb"/>
			<boolean name="banner" value="false"/>
			<rfilter type="box"/>
		</film>
	</sensor>
	<bsdf type="twosided" id="Floor">
		<bsdf type="diffuse">
			<texture type="checkerboard" name="diffuseReflectance">
				<rgb name="color0" value="0.8, 0.7, 0.6"/>
				<rgb name="color1" value="0.1, 0.2, 0.3"/>
				<float name="uoffset" value="0.25"/>
				<float name="voffset" value="0.1"/>
				<float name="uscale" value="3"/>
				<float name="vscale" value="2"/>
			</texture>
		</bsdf>
	</bsdf>
	<bsdf type="roughplastic" id="Plastic">
		<float name="alpha" value="0.2"/>
		<string name="distribution" value="ggx"/>
		<float name="intIOR" value="1.6"/>
		<float name="extIOR" value="1"/>
		<rgb name="diffuseReflectance" value="0.2, 0.5, 0.3"/>
		<rgb name="specularReflectance" value="0.9, 0.9, 0.9"/>
	</bsdf>
	<bsdf type="dielectric" id="Glass">
		<float name="intIOR" value="1.5"/>
		<float name="extIOR" value="1"/>
	</bsdf>
	<shape type="rectangle">
		<transform name="toWorld">
			<scale x="3" y="3"/>
			<rotate x="1" angle="-90"/>
		</transform>
		<ref id="Floor"/>
	</shape>
	<shape type="sphere">
		<point name="center" x="-0.6" y="0.5" z="0"/>
		<float name="radius" value="0.5"/>
		<ref id="Plastic"/>
	</shape>
	<shape type="cube">
		<transform name="toWorld">
			<scale value="0.35"/>
			<translate x="0.7" y="0.35" z="0.2"/>
		</transform>
		<ref id="Glass"/>
	</shape>
	<shape type="rectangle">
		<boolean name="flipNormals" value="true"/>
		<transform name="toWorld">
			<scale x="0.8" y="0.8"/>
			<rotate x="1" angle="-90"/>
			<translate y="2.5"/>
		</transform>
		<emitter type="area">
			<rgb name="radiance" value="6, 5.5, 5"/>
		</emitter>
	</shape>
	<emitter type="constant">
		<rgb name="radiance" value="0.1, 0.12, 0.15"/>
	</emitter>
</scene>
