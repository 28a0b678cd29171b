//! The default back-end: a 4-wide BVH of our own with float boxes, traversed with SSE (one
//! ray, four child boxes per step), with leaves of up to four triangles tested at once
//! ([`TriangleRay::intersect4`]), built by collapsing the binary BVH that `obvhs`'s PLOC
//! builder makes.
//!
//! Why our own: the scenes that matter here are small (the Cornell box has 36 triangles) or
//! middling, and the rays BDPT casts are incoherent, so a traversal step's fixed cost and its
//! mispredicted branches are what counts. The CWBVH's compressed child boxes must be decoded
//! at every node, and its leaves' triangles are tested one by one. Here a node holds its four
//! children's boxes as plain `f32`s laid out for one SSE slab test per axis, the children hit
//! are visited nearest first, subtrees already behind the closest hit are skipped when popped,
//! and a leaf is one packet test. On 200 000 random rays in each shared scene (one thread) it
//! takes 19–26% less time per closest hit and 10–19% less per occlusion test than the CWBVH,
//! with 36% fewer mispredicted branches (cachegrind); `benches/accel.rs` compares the two.
//!
//! The build: `obvhs` makes a binary BVH (PLOC, reinsertion and, for scenes of triangles only,
//! spatial pre-splits: see [`super::build_bvh2`]); each of its subtrees is made a leaf or an
//! inner node by the surface area heuristic, computed bottom-up; the binary inner nodes are then
//! collapsed four to one, opening the child of largest area first.

use super::build_bvh2;
use crate::geometry::{Ray, Vec2};
use crate::shape::{RawHit, Shape, Triangle4, TriangleMesh, TriangleRay};
use obvhs::bvh2::Bvh2;
use std::sync::Arc;

/// The most primitives a leaf holds.
const MAX_LEAF: usize = 4;
/// SAH cost of testing a node's four boxes, relative to one primitive test.
const NODE_COST: f32 = 0.25;
/// SAH cost of testing a leaf (its up to four triangles are tested at once).
const LEAF_COST: f32 = 1.0;
/// Marks a child that is a leaf: `LEAF | packet << 3 | count`.
const LEAF: u32 = 1 << 31;
/// A child slot with no child: its box is empty, so it is never hit, and should a ray with NaN
/// coordinates "hit" it anyway, it is a leaf of no primitives.
const EMPTY: u32 = LEAF;
/// The deepest BVH (in levels of inner nodes) the traversal's fixed-size stack serves.
const MAX_DEPTH: usize = 64;
/// The fixed-size stack's length: each inner node pushes at most three entries.
const STACK: usize = 3 * MAX_DEPTH;

/// A node: the boxes of its four children, as `[min x, max x, min y, max y, min z, max z]` of
/// four lanes each, and the children (inner node indices, leaves or [`EMPTY`]).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node {
    bounds: [[f32; 4]; 6],
    child: [u32; 4],
}

impl Node {
    const EMPTY: Node = Node {
        bounds: [
            [f32::INFINITY; 4],
            [f32::NEG_INFINITY; 4],
            [f32::INFINITY; 4],
            [f32::NEG_INFINITY; 4],
            [f32::INFINITY; 4],
            [f32::NEG_INFINITY; 4],
        ],
        child: [EMPTY; 4],
    };
}

/// The 4-wide BVH back-end (the default).
pub struct Bvh {
    /// Nodes; the root is the first.
    nodes: Vec<Node>,
    /// The leaves' triangles, one packet of up to four per leaf (other shapes' lanes are NaN).
    packets: Vec<Triangle4>,
    /// The scene primitive index of each lane of each packet.
    ids: Vec<[u32; 4]>,
    /// For each packet, the lanes that are not triangles (bit per lane).
    others: Vec<u8>,
    /// Some primitive is not a triangle.
    any_other: bool,
    /// The number of levels of inner nodes on the longest path from the root.
    depth: usize,
    shapes: Vec<Shape>,
    meshes: Arc<Vec<TriangleMesh>>,
}

/// What the build decided for each binary node: the number of primitives under it and
/// whether it becomes a leaf.
struct Plan {
    count: Vec<u32>,
    leaf: Vec<bool>,
}

impl Plan {
    /// SAH, bottom-up: a subtree becomes a leaf when it holds at most [`MAX_LEAF`] primitives
    /// and testing them all costs no more than descending.
    fn new(bvh2: &Bvh2) -> Plan {
        let n = bvh2.nodes.len();
        let mut plan = Plan {
            count: vec![0; n],
            leaf: vec![false; n],
        };
        let mut cost = vec![0f32; n];
        // Children come after their parents in the node list, except that the builders do not
        // promise it: walk a post-order explicitly.
        let mut order = Vec::with_capacity(n);
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            order.push(i);
            let node = &bvh2.nodes[i];
            if node.prim_count == 0 {
                stack.push(node.first_index as usize);
                stack.push(node.first_index as usize + 1);
            }
        }
        for &i in order.iter().rev() {
            let node = &bvh2.nodes[i];
            if node.prim_count > 0 {
                plan.count[i] = node.prim_count;
                plan.leaf[i] = true;
                cost[i] = LEAF_COST;
                continue;
            }
            let (a, b) = (node.first_index as usize, node.first_index as usize + 1);
            plan.count[i] = plan.count[a] + plan.count[b];
            let area = node.aabb().half_area().max(f32::MIN_POSITIVE);
            let inner = NODE_COST
                + (bvh2.nodes[a].aabb().half_area() * cost[a] + bvh2.nodes[b].aabb().half_area() * cost[b]) / area;
            let leaf = LEAF_COST;
            if plan.count[i] as usize <= MAX_LEAF && leaf <= inner {
                plan.leaf[i] = true;
                cost[i] = leaf;
            } else {
                cost[i] = inner;
            }
        }
        plan
    }
}

impl Bvh {
    /// Builds the BVH over `shapes` (which index into `meshes`).
    pub fn build(shapes: &[Shape], meshes: Arc<Vec<TriangleMesh>>) -> Bvh {
        let mut bvh = Bvh {
            nodes: Vec::new(),
            packets: Vec::new(),
            ids: Vec::new(),
            others: Vec::new(),
            any_other: shapes.iter().any(|s| !matches!(s, Shape::Triangle { .. })),
            depth: 0,
            shapes: shapes.to_vec(),
            meshes,
        };
        if let Some(bvh2) = build_bvh2(shapes, &bvh.meshes) {
            let plan = Plan::new(&bvh2);
            bvh.nodes.push(Node::EMPTY);
            bvh.depth = 1;
            if plan.leaf[0] {
                // A root that is one leaf: a node with one child.
                let child = bvh.leaf(&bvh2, 0);
                bvh.set_child(0, 0, &bvh2, 0, child);
            } else {
                bvh.collapse(&bvh2, &plan, 0, 0, 1);
            }
        }
        bvh
    }

    /// Fills node `at` with the children of binary inner node `i`: its two children, opened
    /// (largest area first) until there are four or only leaves are left.
    fn collapse(&mut self, bvh2: &Bvh2, plan: &Plan, i: usize, at: usize, depth: usize) {
        self.depth = self.depth.max(depth);
        let node = &bvh2.nodes[i];
        let mut kids = vec![node.first_index as usize, node.first_index as usize + 1];
        while kids.len() < 4 {
            let open = kids
                .iter()
                .enumerate()
                .filter(|(_, &k)| !plan.leaf[k])
                .max_by(|(_, &a), (_, &b)| {
                    bvh2.nodes[a]
                        .aabb()
                        .half_area()
                        .total_cmp(&bvh2.nodes[b].aabb().half_area())
                })
                .map(|(j, _)| j);
            let Some(j) = open else { break };
            let k = kids.swap_remove(j);
            kids.push(bvh2.nodes[k].first_index as usize);
            kids.push(bvh2.nodes[k].first_index as usize + 1);
        }
        for (lane, &k) in kids.iter().enumerate() {
            let child = if plan.leaf[k] {
                self.leaf(bvh2, k)
            } else {
                self.nodes.push(Node::EMPTY);
                let child = self.nodes.len() - 1;
                self.collapse(bvh2, plan, k, child, depth + 1);
                child as u32
            };
            self.set_child(at, lane, bvh2, k, child);
        }
    }

    /// Writes child `child` (binary node `k`'s box) into lane `lane` of node `at`.
    fn set_child(&mut self, at: usize, lane: usize, bvh2: &Bvh2, k: usize, child: u32) {
        let b = bvh2.nodes[k].aabb();
        let node = &mut self.nodes[at];
        for axis in 0..3 {
            node.bounds[2 * axis][lane] = b.min[axis];
            node.bounds[2 * axis + 1][lane] = b.max[axis];
        }
        node.child[lane] = child;
    }

    /// Packs the primitives under binary node `k` into a new leaf; returns the leaf child.
    fn leaf(&mut self, bvh2: &Bvh2, k: usize) -> u32 {
        let mut packet = Triangle4::EMPTY;
        let mut ids = [u32::MAX; 4];
        let mut others = 0u8;
        let mut count = 0usize;
        let mut stack = vec![k];
        while let Some(i) = stack.pop() {
            let node = &bvh2.nodes[i];
            if node.prim_count == 0 {
                stack.push(node.first_index as usize + 1);
                stack.push(node.first_index as usize);
                continue;
            }
            let start = node.first_index as usize;
            for &id in &bvh2.primitive_indices[start..start + node.prim_count as usize] {
                assert!(count < MAX_LEAF, "a BVH leaf holds at most {MAX_LEAF} primitives");
                ids[count] = id;
                match &self.shapes[id as usize] {
                    Shape::Triangle { mesh, tri } => {
                        packet.set(count, self.meshes[*mesh as usize].vertices(*tri as usize))
                    }
                    _ => others |= 1 << count,
                }
                count += 1;
            }
        }
        self.packets.push(packet);
        self.ids.push(ids);
        self.others.push(others);
        let index = self.packets.len() as u32 - 1;
        assert!(index < 1 << 28, "too many BVH leaves");
        LEAF | index << 3 | count as u32
    }

    /// The nearest hit in leaf `leaf` for `ray` (`tri` its triangle setup, same `t_max`), as a
    /// lane and the primitive's hit.
    #[inline(always)]
    fn test_leaf(&self, ray: &Ray, tri: &TriangleRay, leaf: u32) -> Option<(usize, f32, Vec2)> {
        let index = ((leaf & !LEAF) >> 3) as usize;
        let count = (leaf & 7) as usize;
        let mut best = tri
            .intersect4(&self.packets[index], count)
            .map(|(lane, t, b1, b2)| (lane, t, Vec2::new(b1, b2)));
        if self.any_other {
            let mut others = self.others[index] as u32 & ((1 << count) - 1);
            while others != 0 {
                let lane = others.trailing_zeros() as usize;
                others &= others - 1;
                let mut r = *ray;
                r.t_max = best.map_or(tri.t_max, |b| b.1);
                if let Some((t, uv)) = self.shapes[self.ids[index][lane] as usize].intersect(&self.meshes, &r) {
                    best = Some((lane, t, uv));
                }
            }
        }
        best
    }
}

/// Per-ray constants of the slab test.
struct SlabRay {
    o: [f32; 3],
    inv: [f32; 3],
    /// For each axis, the row of [`Node::bounds`] the ray enters a box by (min for a
    /// non-negative direction), and the one it leaves by.
    near: [usize; 3],
    far: [usize; 3],
}

/// 1 + 2γ₃ (pbrt-v3's robust ray–box test): the far distances are scaled up by this so that
/// rounding never culls a box the ray touches.
const FAR_SCALE: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

impl SlabRay {
    #[inline(always)]
    fn new(ray: &Ray) -> SlabRay {
        let inv = [1.0 / ray.d.x, 1.0 / ray.d.y, 1.0 / ray.d.z];
        let near = [
            (inv[0] < 0.0) as usize,
            2 + (inv[1] < 0.0) as usize,
            4 + (inv[2] < 0.0) as usize,
        ];
        SlabRay {
            o: ray.o.to_array(),
            inv,
            near,
            far: [near[0] ^ 1, near[1] ^ 1, near[2] ^ 1],
        }
    }

    /// The children of `node` the ray's segment `(0, t_max)` passes through (bit `i` for
    /// lane `i`), and their entry distances.
    #[inline(always)]
    fn hits(&self, node: &Node, t_max: f32) -> (u32, [f32; 4]) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of the x86_64 baseline; the loads are of 16-byte aligned rows.
        unsafe {
            use std::arch::x86_64::*;
            let row = |r: usize| _mm_load_ps(node.bounds[r].as_ptr());
            let mut t0 = _mm_setzero_ps();
            let mut t1 = _mm_set1_ps(t_max);
            for axis in 0..3 {
                let o = _mm_set1_ps(self.o[axis]);
                let inv = _mm_set1_ps(self.inv[axis]);
                let near = _mm_mul_ps(_mm_sub_ps(row(self.near[axis]), o), inv);
                let far = _mm_mul_ps(
                    _mm_mul_ps(_mm_sub_ps(row(self.far[axis]), o), inv),
                    _mm_set1_ps(FAR_SCALE),
                );
                // max/min return their second operand when one is NaN (0 · ∞ on a slab
                // plane through the origin): the running bounds then stand.
                t0 = _mm_max_ps(near, t0);
                t1 = _mm_min_ps(far, t1);
            }
            let mask = _mm_movemask_ps(_mm_cmple_ps(t0, t1)) as u32;
            let mut t = [0f32; 4];
            _mm_storeu_ps(t.as_mut_ptr(), t0);
            (mask, t)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let mut mask = 0;
            let mut t = [0f32; 4];
            for lane in 0..4 {
                let (mut t0, mut t1) = (0f32, t_max);
                for axis in 0..3 {
                    let near = (node.bounds[self.near[axis]][lane] - self.o[axis]) * self.inv[axis];
                    let far = (node.bounds[self.far[axis]][lane] - self.o[axis]) * self.inv[axis] * FAR_SCALE;
                    // As the SSE version: a NaN leaves the running bound as it was.
                    t0 = if near > t0 { near } else { t0 };
                    t1 = if far < t1 { far } else { t1 };
                }
                if t0 <= t1 {
                    mask |= 1 << lane;
                }
                t[lane] = t0;
            }
            (mask, t)
        }
    }
}

/// A traversal stack: a fixed array on the machine stack for BVHs of at most [`MAX_DEPTH`]
/// levels (no allocation, no initialisation), a vector for deeper ones.
trait Stack<T: Copy> {
    fn push(&mut self, v: T);
    fn pop(&mut self) -> Option<T>;
}

/// The fixed-size stack. It holds up to [`STACK`] entries: enough for [`MAX_DEPTH`] levels,
/// since a node pushes at most three of its children.
/// The array is borrowed: a traversal that built it and returned it by value would copy its
/// (uninitialised) kilobytes.
struct ArrayStack<'a, T> {
    items: &'a mut [std::mem::MaybeUninit<T>; STACK],
    len: usize,
}

impl<T: Copy> Stack<T> for ArrayStack<'_, T> {
    #[inline(always)]
    fn push(&mut self, v: T) {
        // Bounds-checked: a BVH deeper than MAX_DEPTH never gets here (see `Bvh::depth`).
        self.items[self.len].write(v);
        self.len += 1;
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: entries below `len` were written by `push`.
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

impl<T: Copy> Stack<T> for Vec<T> {
    #[inline(always)]
    fn push(&mut self, v: T) {
        Vec::push(self, v)
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<T> {
        Vec::pop(self)
    }
}

impl Bvh {
    /// The closest hit, with the children a node's box test finds visited nearest first and
    /// pushed subtrees skipped once the closest hit so far is in front of them.
    #[inline(always)]
    fn closest(&self, ray: &Ray, stack: &mut impl Stack<(u32, f32)>) -> Option<RawHit> {
        let slab = SlabRay::new(ray);
        let mut r = *ray;
        let mut tri = TriangleRay::new(ray);
        let mut best: Option<RawHit> = None;
        let mut node = 0u32;
        loop {
            // `node` is an inner node to open, or a leaf to test.
            if node & LEAF == 0 {
                let (mask, t) = slab.hits(&self.nodes[node as usize], r.t_max);
                let child = &self.nodes[node as usize].child;
                if mask != 0 {
                    if mask & (mask - 1) == 0 {
                        node = child[mask.trailing_zeros() as usize];
                        continue;
                    }
                    // Sort the children hit by entry distance, farthest first; push all but
                    // the nearest, which is visited next.
                    let mut hit = [(0u32, 0f32); 4];
                    let mut n = 0;
                    let mut m = mask;
                    while m != 0 {
                        let lane = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let e = (child[lane], t[lane]);
                        let mut j = n;
                        while j > 0 && hit[j - 1].1 < e.1 {
                            hit[j] = hit[j - 1];
                            j -= 1;
                        }
                        hit[j] = e;
                        n += 1;
                    }
                    for &e in &hit[..n - 1] {
                        stack.push(e);
                    }
                    node = hit[n - 1].0;
                    continue;
                }
            } else if let Some((lane, t, uv)) = self.test_leaf(&r, &tri, node) {
                r.t_max = t;
                tri.t_max = t;
                best = Some(RawHit {
                    prim: self.ids[((node & !LEAF) >> 3) as usize][lane],
                    t,
                    uv,
                });
            }
            // Next: the nearest pushed subtree not behind the closest hit.
            loop {
                let Some((n, t)) = stack.pop() else { return best };
                if t <= r.t_max {
                    node = n;
                    break;
                }
            }
        }
    }

    /// Any hit, children in lane order.
    #[inline(always)]
    fn any(&self, ray: &Ray, stack: &mut impl Stack<u32>) -> bool {
        let slab = SlabRay::new(ray);
        let tri = TriangleRay::new(ray);
        let mut node = 0u32;
        loop {
            if node & LEAF == 0 {
                let (mut mask, _) = slab.hits(&self.nodes[node as usize], ray.t_max);
                let child = &self.nodes[node as usize].child;
                if mask != 0 {
                    node = child[mask.trailing_zeros() as usize];
                    mask &= mask - 1;
                    while mask != 0 {
                        stack.push(child[mask.trailing_zeros() as usize]);
                        mask &= mask - 1;
                    }
                    continue;
                }
            } else if self.test_leaf(ray, &tri, node).is_some() {
                return true;
            }
            match stack.pop() {
                Some(n) => node = n,
                None => return false,
            }
        }
    }
}

impl super::RayCaster for Bvh {
    fn intersect(&self, ray: &Ray) -> Option<RawHit> {
        if self.nodes.is_empty() {
            None
        } else if self.depth <= MAX_DEPTH {
            let mut items = [const { std::mem::MaybeUninit::uninit() }; STACK];
            self.closest(
                ray,
                &mut ArrayStack {
                    items: &mut items,
                    len: 0,
                },
            )
        } else {
            self.closest(ray, &mut Vec::new())
        }
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if self.nodes.is_empty() {
            false
        } else if self.depth <= MAX_DEPTH {
            let mut items = [const { std::mem::MaybeUninit::uninit() }; STACK];
            self.any(
                ray,
                &mut ArrayStack {
                    items: &mut items,
                    len: 0,
                },
            )
        } else {
            self.any(ray, &mut Vec::new())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::RayCaster;
    use crate::geometry::Vec3;

    /// BVHs deeper than [`MAX_DEPTH`] traverse with a vector for a stack: the same code as the
    /// fixed-size stack, so both must give identical answers. Forced here on a random scene by
    /// marking its BVH deep (real scenes' BVHs are far shallower: this one's depth is checked).
    #[test]
    fn the_vector_stack_gives_the_same_answers() {
        let mut rng = crate::sampler::rng::Pcg32::new(7, 0);
        let mut next = || rng.next_f32() * 2.0 - 1.0;
        let mut mesh = TriangleMesh::default();
        for k in 0..3000u32 {
            let c = Vec3::new(next(), next(), next()) * 5.0;
            for _ in 0..3 {
                mesh.p.push(c + Vec3::new(next(), next(), next()) * 0.3);
            }
            mesh.indices.extend_from_slice(&[3 * k, 3 * k + 1, 3 * k + 2]);
        }
        let shapes: Vec<Shape> = (0..3000).map(|t| Shape::Triangle { mesh: 0, tri: t }).collect();
        let meshes = Arc::new(vec![mesh]);
        let shallow = Bvh::build(&shapes, meshes.clone());
        assert!(
            shallow.depth > 2 && shallow.depth <= MAX_DEPTH,
            "depth {}",
            shallow.depth
        );
        let mut deep = Bvh::build(&shapes, meshes);
        deep.depth = MAX_DEPTH + 1;
        let mut hits = 0;
        for i in 0..5000 {
            let o = Vec3::new(next(), next(), next()) * 6.0;
            let d = Vec3::new(next(), next(), next()).normalize_or_zero();
            if d == Vec3::ZERO {
                continue;
            }
            let mut ray = Ray::new(o, d);
            if i % 2 == 0 {
                ray.t_max = 3.0;
            }
            let (a, b) = (shallow.intersect(&ray), deep.intersect(&ray));
            assert_eq!(a.map(|h| (h.prim, h.t.to_bits())), b.map(|h| (h.prim, h.t.to_bits())));
            assert_eq!(shallow.occluded(&ray), deep.occluded(&ray));
            hits += a.is_some() as u32;
        }
        assert!(hits > 500, "too few hits ({hits})");
        // Rays with NaN coordinates pass every box test (the slab test keeps its running
        // bounds over NaNs), empty child slots included: they must not index out of bounds.
        for ray in [
            Ray::new(Vec3::NAN, Vec3::X),
            Ray::new(Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 1.0)),
            Ray::new(Vec3::ZERO, Vec3::ZERO),
        ] {
            let _ = (shallow.intersect(&ray), shallow.occluded(&ray));
        }
    }
}
