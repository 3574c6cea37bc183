<scene version="3.0.0">
    <path value="../../common"/>

	<bsdf type="twosided" id="object_bsdf">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.25, 0.7"/>
        </bsdf>
    </bsdf>

    <shape type="disk">
		<transform name="to_world">
			<translate x="0" y="0" z="1.0"/>
		</transform>
        <ref id="object_bsdf"/>
    </shape>

    <include filename="include/shape_scene.xml"/>
</scene>
