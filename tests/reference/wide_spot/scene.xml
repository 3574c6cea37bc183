<scene version="3.0.0">
	<!-- A spot wider than a hemisphere (cutoff_angle 150, beam_width 100
	     degrees, as a user's classroom scene has 135 / 180) pointing up, over
	     a floor and in front of a wall: the floor is lit only by the part of
	     the cone beyond 90 degrees. For tests/bitterli_loader7.rs. -->
	<default name="spp" value="256" />
	<default name="res" value="48" />
	<integrator type="path">
		<integer name="max_depth" value="3" />
	</integrator>
	<sensor type="perspective">
		<float name="fov" value="50" />
		<transform name="to_world">
			<lookat origin="0, 3, 4" target="0, 0.6, 0" up="0, 1, 0" />
		</transform>
		<sampler type="independent">
			<integer name="sample_count" value="$spp" />
		</sampler>
		<film type="hdrfilm">
			<integer name="width" value="$res" />
			<integer name="height" value="$res" />
			<rfilter type="box" />
		</film>
	</sensor>
	<emitter type="spot">
		<transform name="to_world">
			<lookat origin="0.3, 1, 0" target="0.3, 2, 0.2" up="0, 0, 1" />
		</transform>
		<rgb name="intensity" value="4, 3, 2" />
		<float name="cutoff_angle" value="150" />
		<float name="beam_width" value="100" />
	</emitter>
	<shape type="rectangle">
		<transform name="to_world">
			<rotate x="1" angle="-90" />
			<scale value="3" />
		</transform>
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0.7, 0.7, 0.7" />
		</bsdf>
	</shape>
	<shape type="rectangle">
		<transform name="to_world">
			<scale value="3" />
			<translate y="3" z="-2" />
		</transform>
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0.3, 0.6, 0.4" />
		</bsdf>
	</shape>
</scene>
