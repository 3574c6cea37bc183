//! A read-only uniform grid over the records' spheres of influence, for the
//! render's lookups once the fill is done.
//!
//! The loose octree ([`super::octree`]) must take insertions during the
//! fill, and a point query there scans every record centred in up to eight
//! cells per level whose loose bounds reach the point: on the Cornell box
//! at `a = 0.1` about 90 records for each one whose sphere holds the point
//! (measured with callgrind: the octree scan was ~60% of a render sample's
//! instructions, several times the two rays). Here each record is listed
//! in every cell its sphere's bounding box (radius `a R`, and `2 a R` in a
//! second list for relaxed lookups) overlaps, so a query reads one cell.
//! Records whose sphere spans more than [`BIG_CELLS`] cells go into a short
//! list that every query scans, which bounds the lists' length whatever the
//! spread of `R`. Lists are in record order, so sums over them do not
//! depend on the thread count that built the cache.

use glam::{IVec3, Vec3};

/// A record wider than this many cells (radius) is scanned by every query.
const BIG_CELLS: f32 = 4.0;
/// Most cells the grid may have.
const MAX_CELLS: usize = 1 << 21;
/// Most list entries (both lists) the grid may hold; beyond it the cells
/// grow.
const MAX_ENTRIES: usize = 1 << 25;

/// One compressed list per cell: record indices of `cells[c]..cells[c+1]`.
struct Lists {
    starts: Vec<u32>,
    items: Vec<u32>,
    big: Vec<u32>,
}

pub struct Grid {
    min: Vec3,
    inv_cell: f32,
    dims: IVec3,
    strict: Lists,
    relaxed: Lists,
}

impl Grid {
    /// A grid over spheres `(centre, radius of influence)`; `None` if there
    /// are none.
    pub fn build(spheres: &[(Vec3, f32)]) -> Option<Grid> {
        if spheres.is_empty() {
            return None;
        }
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let mut radii: Vec<f32> = Vec::with_capacity(spheres.len());
        for &(p, r) in spheres {
            lo = lo.min(p);
            hi = hi.max(p);
            radii.push(r);
        }
        radii.sort_by(f32::total_cmp);
        let ext = (hi - lo).max(Vec3::splat(1e-6));
        // Cells about the median radius: a typical record then spans 2-3
        // cells a side, and a query's list holds few records that miss.
        let mut cell = radii[radii.len() / 2].max(ext.max_element() * 1e-4);
        loop {
            let dims = (ext / cell).ceil().as_ivec3() + IVec3::ONE;
            let cells = dims.x as usize * dims.y as usize * dims.z as usize;
            if cells > MAX_CELLS {
                cell *= 1.26;
                continue;
            }
            let g = Grid {
                min: lo,
                inv_cell: 1.0 / cell,
                dims,
                strict: Lists::empty(),
                relaxed: Lists::empty(),
            };
            let entries = |scale: f32| -> usize {
                spheres
                    .iter()
                    .map(|&(p, r)| g.span(p, r * scale).map_or(0, |(a, b)| volume(a, b)))
                    .sum()
            };
            if entries(1.0) + entries(2.0) > MAX_ENTRIES {
                cell *= 1.26;
                continue;
            }
            let strict = g.lists(spheres, 1.0);
            let relaxed = g.lists(spheres, 2.0);
            return Some(Grid {
                strict,
                relaxed,
                ..g
            });
        }
    }

    fn cell_of(&self, p: Vec3) -> IVec3 {
        ((p - self.min) * self.inv_cell)
            .floor()
            .as_ivec3()
            .clamp(IVec3::ZERO, self.dims - IVec3::ONE)
    }

    /// The cell range a sphere's bounding box covers, or `None` for a big
    /// sphere (scanned by every query).
    fn span(&self, p: Vec3, r: f32) -> Option<(IVec3, IVec3)> {
        if !(r * self.inv_cell <= BIG_CELLS) {
            return None;
        }
        Some((
            self.cell_of(p - Vec3::splat(r)),
            self.cell_of(p + Vec3::splat(r)),
        ))
    }

    fn index(&self, c: IVec3) -> usize {
        (c.x as usize) + self.dims.x as usize * (c.y as usize + self.dims.y as usize * c.z as usize)
    }

    fn lists(&self, spheres: &[(Vec3, f32)], scale: f32) -> Lists {
        let n = self.dims.x as usize * self.dims.y as usize * self.dims.z as usize;
        let mut counts = vec![0u32; n + 1];
        let mut big = Vec::new();
        let each = |f: &mut dyn FnMut(usize, Option<usize>)| {
            for (i, &(p, r)) in spheres.iter().enumerate() {
                match self.span(p, r * scale) {
                    None => f(i, None),
                    Some((a, b)) => {
                        for z in a.z..=b.z {
                            for y in a.y..=b.y {
                                for x in a.x..=b.x {
                                    f(i, Some(self.index(IVec3::new(x, y, z))));
                                }
                            }
                        }
                    }
                }
            }
        };
        each(&mut |i, c| match c {
            Some(c) => counts[c + 1] += 1,
            None => big.push(i as u32),
        });
        for c in 0..n {
            counts[c + 1] += counts[c];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[n] as usize];
        each(&mut |i, c| {
            if let Some(c) = c {
                items[fill[c] as usize] = i as u32;
                fill[c] += 1;
            }
        });
        Lists {
            starts: counts,
            items,
            big,
        }
    }

    /// Every record whose sphere (grown 2x if `relaxed`) may contain `p`,
    /// in record order within the cell and then the big records.
    pub fn for_each_near(&self, p: Vec3, relaxed: bool, mut f: impl FnMut(u32)) {
        let l = if relaxed { &self.relaxed } else { &self.strict };
        let c = self.index(self.cell_of(p));
        // A point outside the grid's box maps to the nearest border cell,
        // whose lists hold every sphere reaching past the border there.
        for &i in &l.items[l.starts[c] as usize..l.starts[c + 1] as usize] {
            f(i);
        }
        for &i in &l.big {
            f(i);
        }
    }

    /// List entries held (for the report).
    pub fn entries(&self) -> usize {
        self.strict.items.len() + self.relaxed.items.len()
    }
}

impl Lists {
    fn empty() -> Lists {
        Lists {
            starts: Vec::new(),
            items: Vec::new(),
            big: Vec::new(),
        }
    }
}

fn volume(a: IVec3, b: IVec3) -> usize {
    let d = b - a + IVec3::ONE;
    d.x as usize * d.y as usize * d.z as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sphere containing a query point is listed, for strict and
    /// relaxed queries, inside and outside the grid's box; checked against
    /// a linear scan over spheres of widely varying radii.
    #[test]
    fn finds_every_containing_sphere() {
        let mut h = 11u64;
        let mut rnd = || {
            h = crate::sampling::mix64(h);
            crate::sampling::u64_to_unit_f32(h)
        };
        let spheres: Vec<(Vec3, f32)> = (0..3000)
            .map(|_| {
                let p = Vec3::new(rnd(), rnd(), rnd());
                (p, 0.3 * 10f32.powf(-2.5 * rnd()))
            })
            .collect();
        let g = Grid::build(&spheres).unwrap();
        for _ in 0..3000 {
            let q = Vec3::new(rnd(), rnd(), rnd()) * 1.4 - 0.2;
            for relaxed in [false, true] {
                let mut seen = vec![false; spheres.len()];
                g.for_each_near(q, relaxed, |i| seen[i as usize] = true);
                let s = if relaxed { 2.0 } else { 1.0 };
                for (i, (p, r)) in spheres.iter().enumerate() {
                    if (q - *p).length() <= s * r {
                        assert!(seen[i], "sphere {i} at {p} r {r} missed for {q}");
                    }
                }
            }
        }
    }
}
