#!/usr/bin/env python3
"""Reference images for tests/film.rs, rendered with Mitsuba 3.9.1.

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1 \
        python3 tests/film_refs/make_refs.py

The llvm variant evaluates each reconstruction filter exactly (the scalar
variants use a 32-entry table). Each scene is `scene.xml` with one rfilter or
sensor substituted; the same files are what tests/film.rs renders.
"""
import os
import sys

import mitsuba as mi

HERE = os.path.dirname(os.path.abspath(__file__))
SPP = 4096

PINHOLE = """<float name="fov" value="30"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>"""

# Sensor and film variants, box-filtered: (sensor type, sensor params, film params).
SENSORS = {
    "thinlens_focused": ("thinlens", PINHOLE + """
        <float name="aperture_radius" value="0.2"/><float name="focus_distance" value="4"/>""", ""),
    "thinlens_near": ("thinlens", PINHOLE + """
        <float name="aperture_radius" value="0.2"/><float name="focus_distance" value="2.5"/>""", ""),
    "ortho": ("orthographic", """<transform name="to_world"><scale x="1.5" y="1.5"/>
        <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>""", ""),
    "fov_y": ("perspective", PINHOLE.replace('value="30"/>', 'value="25"/><string name="fov_axis" value="y"/>'), ""),
    "crop": ("perspective", PINHOLE, """<integer name="crop_offset_x" value="10"/><integer name="crop_offset_y" value="6"/>
        <integer name="crop_width" value="20"/><integer name="crop_height" value="16"/>"""),
}

INTEGRATORS = {
    "moment": """<integrator type="moment"><integrator type="path" name="nested">
        <integer name="max_depth" value="2"/></integrator></integrator>""",
    "aov": """<integrator type="aov"><string name="aovs" value="dd.y:depth,nn:sh_normal,pp:position,gg:geo_normal,si:shape_index,uv:uv"/>
        <integrator type="path" name="my_image"><integer name="max_depth" value="2"/></integrator></integrator>""",
}

CASES = {
    "box": '<rfilter type="box"/>',
    "tent": '<rfilter type="tent"/>',
    "tent15": '<rfilter type="tent"><float name="radius" value="1.5"/></rfilter>',
    "gaussian": "",  # no rfilter: Mitsuba's default
    "gaussian03": '<rfilter type="gaussian"><float name="stddev" value="0.3"/></rfilter>',
    "mitchell": '<rfilter type="mitchell"/>',
    "catmullrom": '<rfilter type="catmullrom"/>',
    "lanczos": '<rfilter type="lanczos"/>',
    "lanczos2": '<rfilter type="lanczos"><integer name="lobes" value="2"/></rfilter>',
}


def main():
    mi.set_variant("llvm_ad_rgb")
    for name, rfilter in CASES.items():
        render(name, scene_text(rfilter=rfilter))
    for name, (kind, sensor, film) in SENSORS.items():
        render(name, scene_text(rfilter='<rfilter type="box"/>', kind=kind, sensor=sensor, film=film))
    # Integrators that write extra channels (the film's named channels).
    for name, integ in INTEGRATORS.items():
        text = scene_text(rfilter="").replace(
            '<integrator type="path"><integer name="max_depth" value="2"/></integrator>', integ)
        scene = mi.load_string(text)
        mi.render(scene, spp=SPP, seed=1)
        bmp = scene.sensors()[0].film().bitmap()
        out = os.path.join(HERE, f"{name}.exr")
        bmp.write(out)
        print(out, bmp, file=sys.stderr)


def scene_text(rfilter, kind="perspective", sensor=PINHOLE, film=""):
    with open(os.path.join(HERE, "scene.xml")) as f:
        text = f.read()
    return (text.replace("<!--RFILTER-->", rfilter)
            .replace("<!--SENSOR-->", sensor)
            .replace("<!--FILM-->", film)
            .replace('<sensor type="perspective">', f'<sensor type="{kind}">'))


def render(name, text):
    scene = mi.load_string(text)
    img = mi.render(scene, spp=SPP, seed=1)
    bmp = mi.Bitmap(img).convert(component_format=mi.Struct.Type.Float32)
    out = os.path.join(HERE, f"{name}.exr")
    bmp.write(out)
    print(out, file=sys.stderr)


if __name__ == "__main__":
    main()
