<?xml version="1.0" encoding="utf-8"?>
<!--
  Stress: a photon map with no photon in it. The only emitter is a square
  area light at height 1 facing up, away from everything (the floor below
  it and the light's own back): every photon leaves the scene.

  Right answer: the photon pass emits up to its cap (256 photons per photon
  asked for) and stores none; the render log and the report say 0 photons;
  the image is finite and black except the light's (black) back seen by the
  camera: every pixel is 0. The camera sits below the light's plane (z 0.5
  < 1), so it sees only that back; at z 2 it looked down on the emitting
  face edge-on, and whether a few camera samples hit that sliver depended
  on the sample stream (seeds 0 and 2 did at 4 spp).
-->
<scene version="3.0.0">
    <default name="spp" value="4"/>
    <default name="res" value="8"/>
    <integrator type="photonmapper">
        <integer name="global_photons" value="100"/>
        <integer name="gather_rays" value="4"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world">
            <lookat origin="0, -3, 0.5" target="0, 0, 0" up="0, 0, 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="2"/>
        </transform>
    </shape>
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale value="0.3"/>
            <translate z="1"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="10"/>
        </emitter>
    </shape>
</scene>
