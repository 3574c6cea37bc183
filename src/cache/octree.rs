//! A loose octree over the spheres of influence of irradiance records.
//!
//! Ward, Rubinstein and Clear (1988) keep their records in an octree; this
//! one is "loose" (Ulrich 2000): a node's cell is `[c - h, c + h]` and it may
//! hold any record whose centre lies in the cell and whose radius is at most
//! `h / 2`, so every such sphere, even grown twice for a relaxed lookup, lies
//! inside the node's loose bounds `[c - 2h, c + 2h]`. A point query visits
//! only nodes whose loose bounds contain the point (at most eight per
//! level). Records are visited in a fixed order (depth first, children in
//! index order, records in insertion order), so sums over them do not depend
//! on the thread count that built the cache.

use glam::Vec3;

const MAX_DEPTH: u32 = 24;

struct Node {
    center: Vec3,
    half: f32,
    children: [u32; 8],
    items: Vec<u32>,
}

/// The octree: record indices and the centre and radius each was inserted
/// with.
pub struct Octree {
    nodes: Vec<Node>,
}

impl Octree {
    /// An empty tree whose root cell is the cube around `min..max`.
    pub fn new(min: Vec3, max: Vec3) -> Octree {
        let center = (min + max) * 0.5;
        let half = ((max - min).max_element() * 0.5).max(1e-30) * 1.001;
        Octree {
            nodes: vec![Node {
                center,
                half,
                children: [0; 8],
                items: Vec::new(),
            }],
        }
    }

    /// Insert item `id` with centre `p` and radius `radius`.
    pub fn insert(&mut self, id: u32, p: Vec3, radius: f32) {
        let mut n = 0usize;
        let mut depth = 0;
        loop {
            let node = &self.nodes[n];
            let child_half = node.half * 0.5;
            let inside = (p - node.center).abs().max_element() <= node.half;
            if depth >= MAX_DEPTH || !inside || radius > child_half * 0.5 {
                break;
            }
            let d = p - node.center;
            let ci =
                (d.x > 0.0) as usize | ((d.y > 0.0) as usize) << 1 | ((d.z > 0.0) as usize) << 2;
            if node.children[ci] == 0 {
                let off = Vec3::new(
                    if d.x > 0.0 { 1.0 } else { -1.0 },
                    if d.y > 0.0 { 1.0 } else { -1.0 },
                    if d.z > 0.0 { 1.0 } else { -1.0 },
                ) * child_half;
                let c = node.center + off;
                let idx = self.nodes.len() as u32;
                self.nodes.push(Node {
                    center: c,
                    half: child_half,
                    children: [0; 8],
                    items: Vec::new(),
                });
                self.nodes[n].children[ci] = idx;
            }
            n = self.nodes[n].children[ci] as usize;
            depth += 1;
        }
        self.nodes[n].items.push(id);
    }

    /// Call `f` with every item whose node's loose bounds, grown by `reach`,
    /// contain `p` (a superset of the items whose sphere, grown by `reach`,
    /// contains `p`).
    pub fn for_each_near(&self, p: Vec3, reach: f32, mut f: impl FnMut(u32)) {
        let mut stack = [0u32; 8 * MAX_DEPTH as usize + 8];
        let mut sp = 1usize;
        stack[0] = 0;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            for &i in &node.items {
                f(i);
            }
            // Children are pushed in reverse so they are visited in index order.
            for ci in (0..8).rev() {
                let c = node.children[ci];
                if c == 0 {
                    continue;
                }
                let ch = &self.nodes[c as usize];
                if (p - ch.center).abs().max_element() <= 2.0 * ch.half + reach {
                    stack[sp] = c;
                    sp += 1;
                }
            }
        }
    }

    /// Append the tree to `w` (saved preprocessing): its nodes in order.
    pub(crate) fn write(&self, w: &mut crate::codec::Writer) {
        w.u64(self.nodes.len() as u64);
        for n in &self.nodes {
            w.vec3(n.center);
            w.f32(n.half);
            for c in n.children {
                w.u32(c);
            }
            w.u64(n.items.len() as u64);
            for &i in &n.items {
                w.u32(i);
            }
        }
    }

    /// Read what [`Octree::write`] wrote for a cache of `records` records.
    /// The structure is checked so that queries cannot fail: every child
    /// comes after its parent and has one parent (a tree, no cycle), depth
    /// at most `MAX_DEPTH`, every item a record index.
    pub(crate) fn read(r: &mut crate::codec::Reader, records: usize) -> Result<Octree, String> {
        let n = r.count(4 * 13)?;
        if n == 0 {
            return Err("irradiance cache: damaged: an octree without a root".into());
        }
        let mut nodes = Vec::with_capacity(n);
        let mut depth = vec![u32::MAX; n];
        depth[0] = 0;
        for i in 0..n {
            let center = r.vec3()?;
            let half = r.f32()?;
            let mut children = [0u32; 8];
            for c in children.iter_mut() {
                *c = r.u32()?;
            }
            let k = r.count(4)?;
            let mut items = Vec::with_capacity(k);
            for _ in 0..k {
                let it = r.u32()?;
                if it as usize >= records {
                    return Err("irradiance cache: damaged: an octree item is not a record".into());
                }
                items.push(it);
            }
            if depth[i] == u32::MAX {
                return Err("irradiance cache: damaged: an octree node has no parent".into());
            }
            for &c in &children {
                if c == 0 {
                    continue;
                }
                let c = c as usize;
                if c <= i || c >= n || depth[c] != u32::MAX || depth[i] >= MAX_DEPTH {
                    return Err("irradiance cache: damaged: the octree is not a tree".into());
                }
                depth[c] = depth[i] + 1;
            }
            if !(center.is_finite() && half.is_finite()) {
                return Err("irradiance cache: damaged: an octree cell is not finite".into());
            }
            nodes.push(Node {
                center,
                half,
                children,
                items,
            });
        }
        Ok(Octree { nodes })
    }

    /// Number of nodes (for the report).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sphere that contains the query point is visited: checked
    /// against a linear scan over random spheres of widely varying radii,
    /// including points outside the root cell.
    #[test]
    fn finds_every_containing_sphere() {
        let mut t = Octree::new(Vec3::ZERO, Vec3::ONE);
        let mut spheres = Vec::new();
        let mut h = 7u64;
        let mut rnd = || {
            h = crate::sampling::mix64(h);
            crate::sampling::u64_to_unit_f32(h)
        };
        for i in 0..3000u32 {
            let p = Vec3::new(rnd(), rnd(), rnd()) * 1.2 - 0.1;
            let r = 10f32.powf(-3.0 * rnd());
            t.insert(i, p, r);
            spheres.push((p, r));
        }
        for _ in 0..2000 {
            let q = Vec3::new(rnd(), rnd(), rnd()) * 1.2 - 0.1;
            for reach in [0.0f32, 0.05] {
                let mut seen = vec![false; spheres.len()];
                t.for_each_near(q, reach, |i| seen[i as usize] = true);
                for (i, (p, r)) in spheres.iter().enumerate() {
                    // Relaxed lookups grow the radius up to 2x.
                    if (q - *p).length() <= 2.0 * r + reach {
                        assert!(seen[i], "sphere {i} at {p} r {r} missed for {q}");
                    }
                }
            }
        }
    }
}
