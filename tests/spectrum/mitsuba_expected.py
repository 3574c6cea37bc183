"""Expected RGB values for tests/spectrum.rs, from Mitsuba 3 (3.9.1).

Run: python3 tests/spectrum/mitsuba_expected.py
Prints the three reference spectra's RGB as Mitsuba 3 makes them:
  1. a reflectance given as a wavelength:value list (scalar_rgb: the
     srgb texture the loader makes),
  2. an emitter's radiance given as a wavelength:value list (scalar_rgb:
     the pixel of a 1x1 render of a constant emitter),
  3. a 5000 K blackbody radiance (Mitsuba's RGB variants refuse it, so
     scalar_spectral: the mean of a 1x1 render of a constant emitter).
With --table it prints the CIE 1931 table and the D65 illuminant
(360..830 nm, 5 nm) that
src/scene/spectrum.rs holds, as Mitsuba evaluates it.
"""
import sys
import mitsuba as mi

REFL = "400:0.1, 500:0.3, 600:0.6, 700:0.8"
EMIT = "400:1, 500:2, 600:3, 700:2"

def render_constant(spec, spp):
    s = mi.load_string(f'''<scene version="3.0.0">
      <integrator type="path"/>
      <sensor type="perspective">
        <film type="hdrfilm"><integer name="width" value="1"/><integer name="height" value="1"/>
          <rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
      </sensor>
      <emitter type="constant">{spec}</emitter></scene>''')
    img = mi.render(s)
    arr = img.array
    return [float(arr[c]) for c in range(3)]

if "--table" in sys.argv:
    mi.set_variant("scalar_rgb")
    for l in range(360, 831, 5):
        x, y, z = mi.cie1931_xyz(float(l))
        d = mi.cie_d65(float(l))
        print(f"    [{float(x):.9e}, {float(y):.9e}, {float(z):.9e}, {float(d):.9e}],")
    sys.exit(0)

mi.set_variant("scalar_rgb")
b = mi.load_string(f'<bsdf version="3.0.0" type="diffuse"><spectrum name="reflectance" value="{REFL}"/></bsdf>')
print("reflectance list:", list(mi.traverse(b)["reflectance.value"]))
print("emitter list (rgb):", render_constant(f'<spectrum name="radiance" value="{EMIT}"/>', 1))
mi.set_variant("scalar_spectral")
print("emitter list (spectral, 65536 spp):", render_constant(f'<spectrum name="radiance" value="{EMIT}"/>', 65536))
print("blackbody 5000 K (spectral, 65536 spp):",
      render_constant('<spectrum type="blackbody" name="radiance"><float name="temperature" value="5000"/></spectrum>', 65536))
