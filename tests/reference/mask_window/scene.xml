<scene version="3.0.0">
	<!-- A textured `mask` (four vertical bands of opacity 0.25, 0.5, 0.75,
	     1, a 4 x 1 bitmap with nearest filtering) over a `twosided`
	     diffuse, as Bitterli's kitchen's blinds are: a "window" light
	     behind it (seen through it, lighting its back and the floor in
	     front through it), a small light in front lighting it directly, a
	     floor and a back wall (every ray that passes the mask meets the
	     wall: Mitsuba's `path` drops the direct light of a mask seen by a
	     ray that passes it and escapes, see tests/mask_window.rs). The
	     blind is a sheet of two faces 0.05 mm apart, as the kitchen's
	     blinds' mesh is (0.26 mm): Mitsuba continues a ray past a mask
	     from the hit point moved by (1 + max |p_i|) 8.9e-5 along the
	     normal, so it crosses such a sheet once. For tests/mask_window.rs;
	     the reference: make_reference.py. -->
	<default name="spp" value="256"/>
	<default name="res" value="48"/>
	<integrator type="path"/>
	<sensor type="perspective">
		<float name="fov" value="45"/>
		<transform name="to_world"><lookat origin="0.3, 1.2, 4" target="0, 0.9, 0" up="0, 1, 0"/></transform>
		<sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
		<film type="hdrfilm">
			<integer name="width" value="$res"/><integer name="height" value="$res"/>
			<rfilter type="box"/>
		</film>
	</sensor>
	<!-- floor -->
	<shape type="rectangle">
		<transform name="to_world"><rotate x="1" angle="-90"/><scale value="3"/></transform>
		<bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
	</shape>
	<!-- back wall -->
	<shape type="rectangle">
		<transform name="to_world"><scale value="3"/><translate y="1" z="-2"/></transform>
		<bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.35, 0.4"/></bsdf>
	</shape>
	<!-- the blind: [-1, 1] x [0.1, 1.9] at z = 0 -->
	<shape type="rectangle">
		<transform name="to_world"><scale x="1" y="0.9"/><translate y="1"/></transform>
		<bsdf type="mask">
			<texture name="opacity" type="bitmap">
				<string name="filename" value="opacity.exr"/>
				<string name="filter_type" value="nearest"/>
				<boolean name="raw" value="true"/>
			</texture>
			<bsdf type="twosided">
				<bsdf type="diffuse"><rgb name="reflectance" value="0.612066, 0.499505, 0.378676"/></bsdf>
			</bsdf>
		</bsdf>
	</shape>
	<!-- its back face, 0.05 mm behind (the same uvs) -->
	<shape type="rectangle">
		<transform name="to_world"><scale x="1" y="0.9"/><translate y="1" z="-0.00005"/></transform>
		<bsdf type="mask">
			<texture name="opacity" type="bitmap">
				<string name="filename" value="opacity.exr"/>
				<string name="filter_type" value="nearest"/>
				<boolean name="raw" value="true"/>
			</texture>
			<bsdf type="twosided">
				<bsdf type="diffuse"><rgb name="reflectance" value="0.612066, 0.499505, 0.378676"/></bsdf>
			</bsdf>
		</bsdf>
	</shape>
	<!-- the window light behind the blind, facing it -->
	<shape type="rectangle">
		<transform name="to_world"><scale x="0.6" y="0.4"/><translate y="1.3" z="-1.2"/></transform>
		<emitter type="area"><rgb name="radiance" value="6, 6, 5"/></emitter>
	</shape>
	<!-- a small light in front, above and to the right -->
	<shape type="rectangle">
		<transform name="to_world"><scale value="0.2"/><lookat origin="1.5, 2.5, 1.8" target="0, 1, 0" up="0, 1, 0"/></transform>
		<emitter type="area"><rgb name="radiance" value="20, 20, 20"/></emitter>
	</shape>
</scene>
