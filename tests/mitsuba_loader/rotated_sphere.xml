<scene version="3.0.0">
    <sensor type="perspective">
        <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film>
    </sensor>
    <shape type="sphere">
        <point name="center" x="0.1" y="-0.2" z="0.3"/>
        <float name="radius" value="0.8"/>
        <transform name="to_world">
            <rotate x="0.6" y="0" z="0.8" angle="40"/>
            <rotate z="1" angle="-75"/>
            <scale value="1.5"/>
            <translate x="1" y="2" z="3"/>
        </transform>
        <bsdf type="diffuse"/>
    </shape>
</scene>
