//! Mitsuba's `gridvolume`: a dense grid of float32 values from a binary
//! `.vol` file, looked up trilinearly in the unit cube that `to_world`
//! places in the scene.
//!
//! ```xml
//! <volume type="gridvolume" name="sigma_t">
//!     <string name="filename" value="density.vol"/>
//!     <boolean name="use_grid_bbox" value="false"/>  <!-- the file's bbox instead of [0,1]^3 -->
//!     <string name="filter_type" value="trilinear"/> <!-- or "nearest" -->
//!     <string name="wrap_mode" value="clamp"/>       <!-- or "repeat", "mirror" -->
//!     <transform name="to_world"> ... </transform>
//! </volume>
//! ```
//!
//! The `.vol` format (Mitsuba 0.6 and 3, little-endian): bytes 0-2 `VOL`,
//! byte 3 the version (3), then int32 encoding (1 = float32), int32
//! `xres, yres, zres, channels`, six float32 `xmin ymin zmin xmax ymax zmax`
//! (48 bytes of header), then `xres*yres*zres*channels` float32 values with
//! the index `((z*yres + y)*xres + x)*channels + c`. The header is checked
//! against the file's size before anything is allocated.
//!
//! Lookups follow Mitsuba 3's (Dr.Jit texture): texel `i` is centred at
//! `(i + 0.5) / res`; a point at `u` reads `u res - 0.5` and interpolates
//! its two neighbours per axis, whose indices `wrap_mode` brings into
//! `[0, res)`: clamped to the edge texels (`clamp`, the default), taken
//! modulo `res` (`repeat`) or reflected, `-1 -> 0`, `res -> res - 1`
//! (`mirror`). A medium is sampled inside the grid's box only, so the mode
//! shows at the box's faces (interpolation across them) and wherever a
//! volume is looked up outside its box (an `albedo` grid smaller than its
//! homogeneous medium).

use glam::{Mat4, Vec3};

/// How [`Grid::lookup_local`] brings texel indices outside the grid back
/// into it (Mitsuba's `wrap_mode`; see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapMode {
    /// `clamp`: the nearest texel on the border.
    Clamp,
    /// `repeat`: the grid tiles space periodically.
    Repeat,
    /// `mirror`: the grid tiles space, every other copy mirrored.
    Mirror,
}

/// Size of a `.vol` header in bytes.
pub const VOL_HEADER_BYTES: usize = 48;
/// Most values a grid may hold (2^31: 8 GiB of float32).
pub const MAX_GRID_VALUES: u64 = 1 << 31;

/// A dense grid of 1 or 3 channels over the unit cube.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Resolution along x, y, z.
    pub res: [u32; 3],
    /// Values per voxel (1 or 3).
    pub channels: u32,
    /// `((z*yres + y)*xres + x)*channels + c`.
    pub data: Vec<f32>,
    /// The bounding box written in the file (used by `use_grid_bbox`).
    pub file_bbox: (Vec3, Vec3),
    /// Trilinear (`true`) or nearest-neighbour lookups.
    pub trilinear: bool,
    /// How texel indices outside the grid are brought back into it.
    pub wrap: WrapMode,
    /// World space to the grid's unit cube.
    pub to_local: Mat4,
    /// Largest value of any channel.
    pub max: f32,
}

impl Grid {
    /// A one-voxel grid of value `c` over `to_world` applied to the unit
    /// cube: Mitsuba 3's `constvolume`, whose box bounds a `heterogeneous`
    /// medium. `to_world` must be invertible (the loader checks it).
    pub fn constant(c: Vec3, to_world: Mat4) -> Grid {
        Grid {
            res: [1, 1, 1],
            channels: 3,
            data: c.to_array().to_vec(),
            file_bbox: (Vec3::ZERO, Vec3::ONE),
            trilinear: false,
            wrap: WrapMode::Clamp,
            to_local: to_world.inverse(),
            max: c.max_element().max(0.0),
        }
    }

    /// Parse a `.vol` file's bytes. Values must be finite and, where
    /// `non_negative`, at least 0; errors say what was expected.
    pub fn from_vol_bytes(bytes: &[u8]) -> Result<Grid, String> {
        let expected = Self::expected_size(bytes)?;
        if expected != bytes.len() as u64 {
            return Err(Self::size_error(bytes, expected, bytes.len() as u64));
        }
        let f32_at = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let i32_at = |o: usize| i32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let (x, y, z, c) = (i32_at(8), i32_at(12), i32_at(16), i32_at(20));
        let bmin = Vec3::new(f32_at(24), f32_at(28), f32_at(32));
        let bmax = Vec3::new(f32_at(36), f32_at(40), f32_at(44));
        let data: Vec<f32> = bytes[VOL_HEADER_BYTES..]
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        let mut max = 0.0f32;
        for (i, v) in data.iter().enumerate() {
            if !v.is_finite() {
                return Err(format!("voxel value {i} is {v}; values must be finite"));
            }
            max = max.max(*v);
        }
        Ok(Grid {
            res: [x as u32, y as u32, z as u32],
            channels: c as u32,
            data,
            file_bbox: (bmin, bmax),
            trilinear: true,
            wrap: WrapMode::Clamp,
            to_local: Mat4::IDENTITY,
            max,
        })
    }

    fn size_error(header: &[u8], expected: u64, actual: u64) -> String {
        let i32_at = |o: usize| i32::from_le_bytes(header[o..o + 4].try_into().unwrap());
        format!(
            "the .vol header ({} x {} x {} voxels, {} channel(s)) needs {expected} bytes, but the file has {actual}",
            i32_at(8),
            i32_at(12),
            i32_at(16),
            i32_at(20)
        )
    }

    /// Check a `.vol` header (the first [`VOL_HEADER_BYTES`] bytes, or
    /// more) and return the file size it implies.
    pub fn expected_size(bytes: &[u8]) -> Result<u64, String> {
        if bytes.len() < VOL_HEADER_BYTES {
            return Err(format!(
                "a .vol file starts with a {VOL_HEADER_BYTES}-byte header; this one has {} bytes in all",
                bytes.len()
            ));
        }
        if &bytes[0..3] != b"VOL" {
            return Err("not a .vol grid: the file does not start with the bytes 'VOL'".into());
        }
        if bytes[3] != 3 {
            return Err(format!(
                "unsupported .vol version {} (only version 3 exists)",
                bytes[3]
            ));
        }
        let i32_at = |o: usize| i32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let encoding = i32_at(4);
        if encoding != 1 {
            return Err(format!(
                "unsupported .vol encoding {encoding}; only 1 (dense float32) is read"
            ));
        }
        let (x, y, z, c) = (i32_at(8), i32_at(12), i32_at(16), i32_at(20));
        if x < 1 || y < 1 || z < 1 {
            return Err(format!(
                "the .vol header gives a resolution of {x} x {y} x {z}; each must be at least 1"
            ));
        }
        if c != 1 && c != 3 {
            return Err(format!(
                "the .vol header gives {c} channels; 1 (density) or 3 (RGB) are read"
            ));
        }
        let n = x as u64 * y as u64 * z as u64 * c as u64;
        if n > MAX_GRID_VALUES {
            return Err(format!(
                "the .vol header gives {x} x {y} x {z} voxels of {c} channel(s): more than {MAX_GRID_VALUES} values"
            ));
        }
        Ok(VOL_HEADER_BYTES as u64 + 4 * n)
    }

    /// [`Grid::from_vol_bytes`] of a file, whose size is checked against
    /// its header before the rest is read.
    pub fn load(path: &std::path::Path) -> Result<Grid, String> {
        use std::io::Read;
        // The type before the open: opening a FIFO blocks until a writer comes.
        let meta = std::fs::metadata(path).map_err(|e| format!("cannot open: {e}"))?;
        if !meta.is_file() {
            // A device or a FIFO: its length says nothing and its reading
            // may never end (`crate::memory::read_regular_file`).
            return Err(
                "not a regular file (a device, a pipe or a directory), so it is not read".into(),
            );
        }
        let mut f = std::fs::File::open(path).map_err(|e| format!("cannot open: {e}"))?;
        let actual = f.metadata().map_err(|e| e.to_string())?.len();
        let mut header = vec![0u8; VOL_HEADER_BYTES.min(actual as usize)];
        f.read_exact(&mut header).map_err(|e| e.to_string())?;
        let expected = Self::expected_size(&header)?;
        if expected != actual {
            return Err(Self::size_error(&header, expected, actual));
        }
        let mut bytes = header;
        bytes.reserve_exact((actual as usize).saturating_sub(VOL_HEADER_BYTES));
        f.read_to_end(&mut bytes).map_err(|e| e.to_string())?;
        Self::from_vol_bytes(&bytes)
    }

    /// The smallest and largest value of any channel.
    pub fn min_max(&self) -> (f32, f32) {
        let lo = self.data.iter().copied().fold(f32::INFINITY, f32::min);
        (lo, self.max)
    }

    /// The value at `u` in the unit cube (grid coordinates), as RGB (a
    /// one-channel grid gives grey).
    #[inline]
    pub fn lookup_local(&self, u: Vec3) -> Vec3 {
        let [rx, ry, rz] = self.res;
        let res = Vec3::new(rx as f32, ry as f32, rz as f32);
        let wrap = self.wrap;
        if !self.trilinear {
            let i = (u * res).floor();
            return self.voxel(
                wrap_index(wrap, i.x, rx),
                wrap_index(wrap, i.y, ry),
                wrap_index(wrap, i.z, rz),
            );
        }
        let pos = u * res - Vec3::splat(0.5);
        let f = pos.floor();
        let w = pos - f;
        let x0 = wrap_index(wrap, f.x, rx);
        let x1 = wrap_index(wrap, f.x + 1.0, rx);
        let y0 = wrap_index(wrap, f.y, ry);
        let y1 = wrap_index(wrap, f.y + 1.0, ry);
        let z0 = wrap_index(wrap, f.z, rz);
        let z1 = wrap_index(wrap, f.z + 1.0, rz);
        let lerp = |a: Vec3, b: Vec3, t: f32| a + (b - a) * t;
        let c00 = lerp(self.voxel(x0, y0, z0), self.voxel(x1, y0, z0), w.x);
        let c10 = lerp(self.voxel(x0, y1, z0), self.voxel(x1, y1, z0), w.x);
        let c01 = lerp(self.voxel(x0, y0, z1), self.voxel(x1, y0, z1), w.x);
        let c11 = lerp(self.voxel(x0, y1, z1), self.voxel(x1, y1, z1), w.x);
        lerp(lerp(c00, c10, w.y), lerp(c01, c11, w.y), w.z)
    }

    /// The value at world point `p`.
    #[inline]
    pub fn lookup(&self, p: Vec3) -> Vec3 {
        self.lookup_local(self.to_local.transform_point3(p))
    }

    #[inline]
    fn voxel(&self, x: u32, y: u32, z: u32) -> Vec3 {
        let [rx, ry, _] = self.res;
        let i = ((z as usize * ry as usize + y as usize) * rx as usize + x as usize)
            * self.channels as usize;
        if self.channels == 1 {
            Vec3::splat(self.data[i])
        } else {
            Vec3::new(self.data[i], self.data[i + 1], self.data[i + 2])
        }
    }

    /// The ray parameters `(t0, t1)` where `o + t d` is inside the grid's
    /// box (the unit cube in grid space), clipped to `[0, tmax]`; `None` if
    /// the ray misses it.
    pub fn clip(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<(f32, f32)> {
        let lo = self.to_local.transform_point3(o);
        let ld = self.to_local.transform_vector3(d);
        let mut t0 = 0.0f32;
        let mut t1 = tmax;
        for a in 0..3 {
            let inv = 1.0 / ld[a];
            let mut ta = (0.0 - lo[a]) * inv;
            let mut tb = (1.0 - lo[a]) * inv;
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            if ta.is_nan() || tb.is_nan() {
                // Parallel to the slab: inside it or not at all.
                if lo[a] < 0.0 || lo[a] > 1.0 {
                    return None;
                }
                continue;
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

/// Texel index `i` (an integer-valued float, possibly outside `[0, r)`)
/// brought into `[0, r)` by `wrap` (Dr.Jit's texture wrap modes). Indices
/// beyond 1e12 (a point far outside the grid) saturate first.
#[inline]
fn wrap_index(wrap: WrapMode, i: f32, r: u32) -> u32 {
    let r = r as i64;
    let i = i.clamp(-1e12, 1e12) as i64;
    let k = match wrap {
        WrapMode::Clamp => i.clamp(0, r - 1),
        WrapMode::Repeat => i.rem_euclid(r),
        WrapMode::Mirror => {
            let m = i.rem_euclid(2 * r);
            if m >= r {
                2 * r - 1 - m
            } else {
                m
            }
        }
    };
    k as u32
}

/// The bytes of a `.vol` file holding `data` (for tests and tools).
pub fn vol_bytes(res: [u32; 3], channels: u32, bbox: (Vec3, Vec3), data: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(VOL_HEADER_BYTES + 4 * data.len());
    out.extend_from_slice(b"VOL");
    out.push(3);
    for v in [
        1i32,
        res[0] as i32,
        res[1] as i32,
        res[2] as i32,
        channels as i32,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [bbox.0.x, bbox.0.y, bbox.0.z, bbox.1.x, bbox.1.y, bbox.1.z] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(data: &[f32], res: [u32; 3]) -> Grid {
        Grid::from_vol_bytes(&vol_bytes(res, 1, (Vec3::ZERO, Vec3::ONE), data)).unwrap()
    }

    #[test]
    fn trilinear_between_texel_centres_and_clamped_at_edges() {
        let g = grid(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], [2, 2, 2]);
        // Texel centres at 0.25 and 0.75.
        assert_eq!(g.lookup_local(Vec3::splat(0.25)).x, 0.0);
        assert_eq!(g.lookup_local(Vec3::splat(0.75)).x, 7.0);
        assert_eq!(g.lookup_local(Vec3::new(0.5, 0.25, 0.25)).x, 0.5);
        assert_eq!(g.lookup_local(Vec3::new(0.0, 0.25, 0.25)).x, 0.0);
        assert!((g.lookup_local(Vec3::splat(0.5)).x - 3.5).abs() < 1e-6);
        assert_eq!(g.max, 7.0);
    }

    #[test]
    fn wrap_modes_bring_texels_back_into_the_grid() {
        // One row of 4 texels (0, 1, 2, 3), centres at 1/8, 3/8, 5/8, 7/8.
        let mut g = grid(&[0.0, 1.0, 2.0, 3.0], [4, 1, 1]);
        let at = |g: &Grid, x: f32| g.lookup_local(Vec3::new(x, 0.5, 0.5)).x;
        // Between the last centre and the next period's first: clamp holds
        // 3, repeat blends 3 into 0, mirror blends 3 into 3.
        assert_eq!(at(&g, 1.0), 3.0);
        g.wrap = WrapMode::Repeat;
        assert!((at(&g, 1.0) - 1.5).abs() < 1e-6);
        assert!((at(&g, 1.0 + 3.0 / 8.0) - 1.0).abs() < 1e-6);
        assert!((at(&g, -1.0 + 5.0 / 8.0) - 2.0).abs() < 1e-6);
        g.wrap = WrapMode::Mirror;
        assert_eq!(at(&g, 1.0), 3.0);
        // 1 + 3/8 is the mirror image of 5/8 (texel 2); -1/8 of 1/8.
        assert!((at(&g, 1.0 + 3.0 / 8.0) - 2.0).abs() < 1e-6);
        assert!((at(&g, -1.0 / 8.0) - 0.0).abs() < 1e-6);
        assert!((at(&g, -3.0 / 8.0) - 1.0).abs() < 1e-6);
        // Nearest: the texel containing the point, wrapped.
        g.trilinear = false;
        g.wrap = WrapMode::Repeat;
        assert_eq!(at(&g, 1.1), 0.0);
        assert_eq!(at(&g, -0.1), 3.0);
        g.wrap = WrapMode::Mirror;
        assert_eq!(at(&g, 1.1), 3.0);
        assert_eq!(at(&g, -0.3), 1.0);
        // Far outside: no overflow.
        assert!(at(&g, 1e30).is_finite());
    }

    #[test]
    fn header_must_match_the_size() {
        let mut b = vol_bytes([2, 2, 2], 1, (Vec3::ZERO, Vec3::ONE), &[0.0; 8]);
        b.pop();
        let e = Grid::from_vol_bytes(&b).unwrap_err();
        assert!(e.contains("needs 80 bytes") && e.contains("79"), "{e}");
        // A header claiming 2^33 voxels in a short file: refused before
        // allocating anything.
        let mut b = vol_bytes([2, 2, 2], 1, (Vec3::ZERO, Vec3::ONE), &[0.0; 8]);
        b[8..12].copy_from_slice(&65536i32.to_le_bytes());
        b[12..16].copy_from_slice(&65536i32.to_le_bytes());
        let e = Grid::from_vol_bytes(&b).unwrap_err();
        assert!(e.contains("more than 2147483648 values"), "{e}");
        let e = Grid::from_vol_bytes(b"VOX\x03").unwrap_err();
        assert!(e.contains("header"), "{e}");
        let mut b = vol_bytes([1, 1, 1], 1, (Vec3::ZERO, Vec3::ONE), &[f32::NAN]);
        assert!(Grid::from_vol_bytes(&b).unwrap_err().contains("finite"));
        b[4] = 2;
        assert!(Grid::from_vol_bytes(&b).unwrap_err().contains("encoding"));
    }

    #[test]
    fn clip_to_the_unit_cube() {
        let g = grid(&[1.0], [1, 1, 1]);
        let (t0, t1) = g
            .clip(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, f32::INFINITY)
            .unwrap();
        assert_eq!((t0, t1), (1.0, 2.0));
        assert!(g.clip(Vec3::new(-1.0, 2.0, 0.5), Vec3::X, 10.0).is_none());
        assert_eq!(
            g.clip(Vec3::new(0.5, 0.5, 0.5), Vec3::Z, 0.25),
            Some((0.0, 0.25))
        );
    }
}
