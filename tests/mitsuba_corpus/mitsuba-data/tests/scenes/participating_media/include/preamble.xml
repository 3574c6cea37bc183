<scene version='2.0.0'>
    <default name="spp" value="64"/>
    <default name="res" value="48"/>
</scene>
