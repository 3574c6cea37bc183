<scene version="3.0.0">
    <path value="../../common"/>

	<bsdf type="plastic" id="object_bsdf">
		<rgb name="diffuse_reflectance" value="0.1, 0.27, 0.36"/>
        <float name="int_ior" value="1.9"/>
	</bsdf>

    <include filename="include/matpreview.xml"/>
</scene>