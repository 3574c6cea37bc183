<scene version="3.0.0">
	<!-- A `homogeneous` medium with a gridvolume albedo (Mitsuba's
	     docs/scenes/medium_homogeneous_sss_textured.xml does this): a 4^3
	     checker of albedo 0.2 / 0.95 over [0, 1]^3, repeated (wrap_mode) over
	     a [-1, 1]^3 cube with a null boundary, sigma_t 3, in a constant
	     environment and under a small area light. For
	     tests/homogeneous_albedo.rs; the reference: make_reference.py. -->
	<default name="spp" value="256"/>
	<default name="res" value="48"/>
	<integrator type="volpath"><integer name="max_depth" value="64"/></integrator>
	<sensor type="perspective">
		<float name="fov" value="45"/>
		<transform name="to_world"><lookat origin="3, 2.5, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
		<sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
		<film type="hdrfilm">
			<integer name="width" value="$res"/><integer name="height" value="$res"/>
			<rfilter type="box"/>
		</film>
	</sensor>
	<medium id="fog" type="homogeneous">
		<float name="sigma_t" value="3"/>
		<volume name="albedo" type="gridvolume">
			<string name="filename" value="albedo.vol"/>
			<string name="wrap_mode" value="repeat"/>
			<string name="filter_type" value="nearest"/>
		</volume>
	</medium>
	<shape type="cube">
		<bsdf type="null"/>
		<ref id="fog" name="interior"/>
	</shape>
	<emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>
	<shape type="rectangle">
		<transform name="to_world"><scale value="0.5"/><lookat origin="0, 3, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
		<emitter type="area"><rgb name="radiance" value="20"/></emitter>
	</shape>
</scene>
