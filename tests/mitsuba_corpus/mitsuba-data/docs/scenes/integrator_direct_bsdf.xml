<!-- MI test scene from Eric Veach's thesis - modeled
     after a file by Steve Marschner (CS667)
-->
<scene version="3.0.0">
    <path value="../../common"/>

	<integrator type="direct">
		<integer name="emitter_samples" value="0"/>
		<integer name="bsdf_samples" value="1"/>
	</integrator>

    <include filename="include/veach_mis.xml"/>
</scene>
