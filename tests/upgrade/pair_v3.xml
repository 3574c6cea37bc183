<?xml version="1.0" encoding="utf-8"?>
<!-- pair_v06.xml written for Mitsuba 3 by hand: snake_case names, the
     diffuse BSDF's reflectance, and the checkerboard's uoffset, voffset,
     uscale, vscale as to_uv = scale(3, 2) * translate(0.25, 0.1).
     tests/upgrade_v06.rs renders both. -->
<scene version="3.0.0">
	<integrator type="path">
		<integer name="max_depth" value="5"/>
		<integer name="rr_depth" value="3"/>
		<boolean name="hide_emitters" value="false"/>
	</integrator>
	<sensor type="perspective">
		<float name="fov" value="50"/>
		<string name="fov_axis" value="x"/>
		<float name="near_clip" value="0.01"/>
		<float name="far_clip" value="100"/>
		<transform name="to_world">
			<lookat origin="0, 1, 4" target="0, 0.3, 0" up="0, 1, 0"/>
		</transform>
		<sampler type="independent">
			<integer name="sample_count" value="16"/>
		</sampler>
		<film type="hdrfilm">
			<integer name="width" value="24"/>
			<integer name="height" value="16"/>
			<string name="file_format" value="openexr"/>
			<string name="pixel_format" value="rgb"/>
			<rfilter type="box"/>
		</film>
	</sensor>
	<bsdf type="twosided" id="Floor">
		<bsdf type="diffuse">
			<texture type="checkerboard" name="reflectance">
				<rgb name="color0" value="0.8, 0.7, 0.6"/>
				<rgb name="color1" value="0.1, 0.2, 0.3"/>
				<transform name="to_uv">
					<translate x="0.25" y="0.1"/>
					<scale x="3" y="2"/>
				</transform>
			</texture>
		</bsdf>
	</bsdf>
	<bsdf type="roughplastic" id="Plastic">
		<float name="alpha" value="0.2"/>
		<string name="distribution" value="ggx"/>
		<float name="int_ior" value="1.6"/>
		<float name="ext_ior" value="1"/>
		<rgb name="diffuse_reflectance" value="0.2, 0.5, 0.3"/>
		<rgb name="specular_reflectance" value="0.9, 0.9, 0.9"/>
	</bsdf>
	<bsdf type="dielectric" id="Glass">
		<float name="int_ior" value="1.5"/>
		<float name="ext_ior" value="1"/>
	</bsdf>
	<shape type="rectangle">
		<transform name="to_world">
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
		<transform name="to_world">
			<scale value="0.35"/>
			<translate x="0.7" y="0.35" z="0.2"/>
		</transform>
		<ref id="Glass"/>
	</shape>
	<shape type="rectangle">
		<boolean name="flip_normals" value="true"/>
		<transform name="to_world">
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
