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
//! Records whose sphere spans more than [`BIG_CELLS`] cells go to a coarser
//! level of cells `BIG_CELLS` times as wide (recursively; a level with at
//! most [`MIN_COARSER`] of them keeps a short list that every query scans),
//! which bounds the lists' length whatever the spread of `R`: with one flat
//! list of them, the ~27 widest records of the plain Cornell box's cache
//! were scanned by every lookup, 60% of its instructions. The relaxed (2x)
//! list has a grid of its own, cells of its own median radius. Lists are in
//! record order, level by level, so sums over them do not depend on the
//! thread count that built the cache.

use glam::{IVec3, Vec3};

/// A record wider than this many cells (radius) goes to the coarser level.
const BIG_CELLS: f32 = 4.0;
/// A level keeps its big spheres in a flat list (scanned by every query)
/// when there are at most this many; more go to a coarser level.
const MIN_COARSER: usize = 4;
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

/// The uniform grid over the records' spheres: a strict list (radius `a R`) and a relaxed one (`2 a
/// R`).
pub struct Grid {
    strict: Sub,
    relaxed: Sub,
}

/// One list of spheres (radius scaled by the list's factor) on a grid of
/// its own, cells of the median scaled radius: the relaxed list (2x) has
/// cells twice the strict list's, so that its spheres span as many cells
/// and the same few records fall in its big list (with the strict list's
/// cells, every sphere wider than 2 cells was scanned by every relaxed
/// query: ~34k instructions a relaxed lookup, measured with callgrind on
/// the plain Cornell box, 16x a strict one).
struct Sub {
    min: Vec3,
    inv_cell: f32,
    dims: IVec3,
    lists: Lists,
    /// The spheres wider than [`BIG_CELLS`] of these cells, on cells
    /// `BIG_CELLS` times as wide (their `big` list then holds only those
    /// too wide for every level, or a few).
    coarser: Option<Box<Sub>>,
}

impl Grid {
    /// The grid over `spheres` (centre, radius `a R`), or `None` if empty.
    pub fn build(spheres: &[(Vec3, f32)]) -> Option<Grid> {
        Some(Grid {
            strict: Sub::build(spheres, 1.0)?,
            relaxed: Sub::build(spheres, 2.0)?,
        })
    }

    /// Every record whose sphere (grown 2x if `relaxed`) may contain `p`,
    /// in record order within the cell and then the big records.
    pub fn for_each_near(&self, p: Vec3, relaxed: bool, f: impl FnMut(u32)) {
        if relaxed {
            self.relaxed.for_each_near(p, f)
        } else {
            self.strict.for_each_near(p, f)
        }
    }

    /// List entries held (for the report).
    pub fn entries(&self) -> usize {
        self.strict.lists.items.len() + self.relaxed.lists.items.len()
    }
}

impl Sub {
    /// The list of `spheres` (radius times `scale`), cells of their median
    /// scaled radius (at least `min_cell`), the big ones on a coarser level.
    fn build(spheres: &[(Vec3, f32)], scale: f32) -> Option<Sub> {
        let ids: Vec<u32> = (0..spheres.len() as u32).collect();
        Sub::level(spheres, &ids, scale, 0.0)
    }

    fn level(spheres: &[(Vec3, f32)], ids: &[u32], scale: f32, min_cell: f32) -> Option<Sub> {
        if ids.is_empty() {
            return None;
        }
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let mut radii: Vec<f32> = Vec::with_capacity(ids.len());
        for &i in ids {
            let (p, r) = spheres[i as usize];
            lo = lo.min(p);
            hi = hi.max(p);
            radii.push(r * scale);
        }
        radii.sort_by(f32::total_cmp);
        let ext = (hi - lo).max(Vec3::splat(1e-6));
        let mut cell = radii[radii.len() / 2]
            .max(min_cell)
            .max(ext.max_element() * 1e-4);
        loop {
            let dims = (ext / cell).ceil().as_ivec3() + IVec3::ONE;
            let cells = dims.x as usize * dims.y as usize * dims.z as usize;
            if cells > MAX_CELLS {
                cell *= 1.26;
                continue;
            }
            let g = Sub {
                min: lo,
                inv_cell: 1.0 / cell,
                dims,
                lists: Lists::empty(),
                coarser: None,
            };
            let entries: usize = ids
                .iter()
                .map(|&i| {
                    let (p, r) = spheres[i as usize];
                    g.span(p, r * scale).map_or(0, |(a, b)| volume(a, b))
                })
                .sum();
            if entries > MAX_ENTRIES / 4 {
                cell *= 1.26;
                continue;
            }
            let mut lists = g.lists(spheres, ids, scale);
            // Spheres too wide for these cells go to a level of cells
            // BIG_CELLS times as wide, unless so few that a scan is cheaper.
            let coarser = if lists.big.len() > MIN_COARSER && cell.is_finite() {
                let big = std::mem::take(&mut lists.big);
                Sub::level(spheres, &big, scale, cell * BIG_CELLS).map(Box::new)
            } else {
                None
            };
            return Some(Sub {
                lists,
                coarser,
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

    fn lists(&self, spheres: &[(Vec3, f32)], ids: &[u32], scale: f32) -> Lists {
        let n = self.dims.x as usize * self.dims.y as usize * self.dims.z as usize;
        let mut counts = vec![0u32; n + 1];
        let mut big = Vec::new();
        let each = |f: &mut dyn FnMut(usize, Option<usize>)| {
            for &i in ids {
                let (p, r) = spheres[i as usize];
                let i = i as usize;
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

    /// Every sphere of this list that may contain `p`, in record order
    /// within the cell and then the big records.
    fn for_each_near(&self, p: Vec3, mut f: impl FnMut(u32)) {
        let mut level = Some(self);
        while let Some(g) = level {
            let l = &g.lists;
            let c = g.index(g.cell_of(p));
            // A point outside the grid's box maps to the nearest border
            // cell, whose lists hold every sphere reaching past the border
            // there.
            for &i in &l.items[l.starts[c] as usize..l.starts[c + 1] as usize] {
                f(i);
            }
            for &i in &l.big {
                f(i);
            }
            level = g.coarser.as_deref();
        }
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

/// Cells in the span `a..=b` (0 for a span that ends before it starts).
fn volume(a: IVec3, b: IVec3) -> usize {
    let d = (b - a + IVec3::ONE).max(IVec3::ZERO);
    d.x as usize * d.y as usize * d.z as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wide spheres sit on coarser levels instead of a list every query
    /// scans: 3000 spheres of radius 0.01 and 200 of 0.1-0.3 in the unit
    /// cube; a query visits on average at most 50 spheres (measured 26.2,
    /// for 6.1 containing it: a cube cell list over-counts a sphere by
    /// about its bounding box's volume; the flat list of the 200 wide ones
    /// alone was 200 visits a query).
    #[test]
    fn wide_spheres_are_not_scanned_by_every_query() {
        let mut h = 5u64;
        let mut rnd = || {
            h = crate::sampling::mix64(h);
            crate::sampling::u64_to_unit_f32(h)
        };
        let mut spheres: Vec<(Vec3, f32)> = (0..3000)
            .map(|_| (Vec3::new(rnd(), rnd(), rnd()), 0.01))
            .collect();
        spheres.extend((0..200).map(|_| (Vec3::new(rnd(), rnd(), rnd()), 0.1 + 0.2 * rnd())));
        let g = Grid::build(&spheres).unwrap();
        let (mut visits, mut inside) = (0usize, 0usize);
        let queries = 2000;
        for _ in 0..queries {
            let q = Vec3::new(rnd(), rnd(), rnd());
            g.for_each_near(q, false, |i| {
                visits += 1;
                let (p, r) = spheres[i as usize];
                inside += usize::from((q - p).length() <= r);
            });
        }
        let (v, c) = (
            visits as f64 / queries as f64,
            inside as f64 / queries as f64,
        );
        assert!(v <= 50.0, "{v} visits a query for {c} containing spheres");
    }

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
