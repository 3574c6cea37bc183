<scene version="3.0.0">
    <path value="../../common"/>

    <bsdf type="roughconductor" id="object_bsdf">
        <string name="distribution" value="beckmann"/>
        <float name="alpha" value="0.1"/>
        <string name="material" value="Cu"/>
	</bsdf>

    <include filename="include/matpreview.xml"/>
</scene>