<scene version="3.0.0">
    <sensor type="perspective">
        <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film>
    </sensor>
    <shape type="cylinder">
        <point name="p0" x="0.1" y="-0.2" z="-0.5"/>
        <point name="p1" x="-0.2" y="0.3" z="0.7"/>
        <float name="radius" value="0.6"/>
        <transform name="to_world">
            <scale x="1.5" y="1.5" z="2"/>
            <rotate x="1.0" angle="-35"/>
            <rotate y="1.0" angle="-25"/>
            <translate x="0.0" y="-2.0" z="-2.0"/>
        </transform>
        <bsdf type="diffuse"/>
    </shape>
</scene>
