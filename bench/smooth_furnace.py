#!/usr/bin/env python3
"""Furnaces around coarse smooth-shaded meshes (parity18): caustica against
Mitsuba 3 for the non-dielectric BSDFs.

Writes an 8x4 UV sphere (closed; `coarse`), its upper half (an open cap
facing the camera; `cap`) and, if given `--ico OBJ`, any other mesh, each
with vertex normals; a constant environment of radiance 1; 32x32, fov 40,
`path` with max_depth -1; the image mean over pixels and channels per seed.

    python3 bench/smooth_furnace.py --dir /tmp/sf --bin target/release/caustica \
        [--mitsuba] [--spp 256] [--seeds 4] [--offset 0] [--only cap_plastic,...]

Prints per scene: mean, standard error over the seeds, per-render spread.
tests/smooth_brdf_furnace.rs holds Mitsuba 3.9.1's figures for four scenes.
"""
import argparse, json, math, os, subprocess, sys

import numpy as np

BSDFS = {
    'diffuse': '<bsdf type="diffuse"><rgb name="reflectance" value="0.9"/></bsdf>',
    'twosided': '<bsdf type="twosided"><bsdf type="diffuse"><rgb name="reflectance" value="0.9"/></bsdf></bsdf>',
    'plastic': '<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.8"/></bsdf>',
    'roughplastic': '<bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.8"/><float name="alpha" value="0.2"/></bsdf>',
    'conductor': '<bsdf type="conductor"/>',
    'roughconductor': '<bsdf type="roughconductor"><float name="alpha" value="0.3"/></bsdf>',
    'principled': '<bsdf type="principled"><rgb name="base_color" value="0.8"/><float name="roughness" value="0.4"/></bsdf>',
    'twosidedcond': '<bsdf type="twosided"><bsdf type="roughconductor"><float name="alpha" value="0.3"/></bsdf></bsdf>',
}

XML = '''<scene version="3.0.0">
  <default name="spp" value="64"/>
  <default name="res" value="32"/>
  <integrator type="path"><integer name="max_depth" value="-1"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/>
      <rfilter type="box"/><string name="pixel_format" value="rgb"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="obj"><string name="filename" value="{mesh}.obj"/>
    {bsdf}
  </shape>
</scene>'''


def uv_sphere(path, cap, nu=8, nv=4):
    rows = nv // 2 if cap else nv
    v, f = [], []
    for j in range(rows + 1):
        th = math.pi * j / nv
        for i in range(nu + 1):
            ph = 2 * math.pi * i / nu
            v.append((math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)))
    idx = lambda i, j: j * (nu + 1) + i + 1
    for j in range(rows):
        for i in range(nu):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            if j > 0:
                f.append((a, c, b))
            if j < nv - 1:
                f.append((a, d, c))
    with open(path, 'w') as o:
        for p in v:
            o.write("v %f %f %f\n" % p)
        for p in v:
            o.write("vn %f %f %f\n" % p)
        for t in f:
            o.write("f %d//%d %d//%d %d//%d\n" % (t[0], t[0], t[1], t[1], t[2], t[2]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--dir', required=True)
    ap.add_argument('--bin')
    ap.add_argument('--mitsuba', action='store_true')
    ap.add_argument('--ico', help='another smooth OBJ, as mesh "ico"')
    ap.add_argument('--spp', type=int, default=256)
    ap.add_argument('--seeds', type=int, default=4)
    ap.add_argument('--offset', type=int, default=0)
    ap.add_argument('--only', default='')
    ap.add_argument('--json')
    a = ap.parse_args()
    os.makedirs(a.dir, exist_ok=True)
    uv_sphere(os.path.join(a.dir, 'coarse.obj'), False)
    uv_sphere(os.path.join(a.dir, 'cap.obj'), True)
    meshes = ['coarse', 'cap']
    if a.ico:
        subprocess.run(['cp', a.ico, os.path.join(a.dir, 'ico.obj')], check=True)
        meshes.append('ico')
    import mitsuba as mi
    mi.set_variant('scalar_rgb')
    mi.set_log_level(mi.LogLevel.Warn)
    only = set(x for x in a.only.split(',') if x)
    out = {}
    for mesh in meshes:
        for k, b in BSDFS.items():
            name = '%s_%s' % (mesh, k)
            if only and name not in only:
                continue
            xml = os.path.join(a.dir, name + '.xml')
            open(xml, 'w').write(XML.format(mesh=mesh, bsdf=b))
            m = []
            if a.mitsuba:
                sc = mi.load_file(xml, spp=a.spp, res=32)
            for s in range(a.offset, a.offset + a.seeds):
                if a.mitsuba:
                    img = np.array(mi.render(sc, seed=s), dtype=np.float64)
                else:
                    exr = os.path.join(a.dir, 'out_%d.exr' % os.getpid())
                    subprocess.run([a.bin, 'render', xml, '-o', exr, '--spp', str(a.spp),
                                    '--seed', str(s), '-q', '--threads', '1'], check=True)
                    img = np.array(mi.Bitmap(exr), dtype=np.float64)
                m.append(float(img[:, :, :3].mean()))
            out[name] = m
            sd = np.std(m, ddof=1) if len(m) > 1 else float('nan')
            print('%-22s %.5f +- %.5f (spread %.5f, %d x %d spp)'
                  % (name, np.mean(m), sd / math.sqrt(len(m)), sd, len(m), a.spp), flush=True)
    if a.json:
        json.dump(out, open(a.json, 'w'))


if __name__ == '__main__':
    sys.exit(main())
