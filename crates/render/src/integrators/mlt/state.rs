//! The state of a path-space Markov chain: a complete path x̄ with its measurement contribution
//! f(x̄), the image point it lands on and the scalar target f*(x̄) = luminance f(x̄).

use crate::geometry::Vec2;
use crate::path::full::{FullPath, PathDensities};
use crate::path::{Vertex, VertexKind};
use crate::scene::{LocalRayCount, Scene};
use crate::spectrum::Rgb;

/// Which paths the chains sample. Paths outside it have f* = 0 (they are never a chain state);
/// the short ones are rendered by the ordinary Monte Carlo pass instead (thesis §11.5).
#[derive(Clone, Copy, Debug)]
pub struct PathDomain {
    /// Largest number of edges k (pbrt-v3's maxdepth + 1).
    pub max_edges: usize,
    /// Smallest number of edges: 3 when direct lighting (k ≤ 2) is computed separately.
    pub min_edges: usize,
    /// The raster region the film records, `[min, max)`: paths landing elsewhere have f* = 0.
    pub raster: (Vec2, Vec2),
}

impl PathDomain {
    /// True if the chains sample paths of this length.
    pub fn contains(&self, vertices: &[Vertex]) -> bool {
        let k = vertices.len().saturating_sub(1);
        k >= self.min_edges && k <= self.max_edges
    }
}

/// A chain state: the path, f(x̄), its raster position and f*(x̄) > 0.
#[derive(Clone, Debug)]
pub struct MltPath {
    /// The path x₀ … x_k, light to eye.
    pub path: FullPath,
    /// Its measurement contribution f(x̄) (thesis eq. 8.7; the reduced f̃ with delta vertices).
    pub f: Rgb,
    /// Where it meets the image.
    pub p_raster: Vec2,
    /// f*(x̄) = luminance of f(x̄), the chain's target density (unnormalised).
    pub fstar: f64,
    /// The per-vertex densities in the reduced measure of [`FullPath::reduced_densities`],
    /// computed once with f: every mutation's T(x̄→ȳ) and T(ȳ→x̄) reads them.
    densities: PathDensities,
}

impl MltPath {
    /// Number of edges k.
    pub fn edges(&self) -> usize {
        self.path.edges()
    }
    /// The vertices.
    pub fn vertices(&self) -> &[Vertex] {
        &self.path.vertices
    }
    /// The per-vertex densities (both directions) of the path, in the reduced measure of
    /// [`FullPath::reduced_densities`] in which its f is f̃.
    pub fn densities(&self) -> &PathDensities {
        &self.densities
    }

    /// Evaluates a candidate path: `None` unless it lies in the domain, ends at the camera,
    /// has f* > 0 and the edges in `test_edges` (those not already known to be unblocked) are
    /// visible.
    pub fn evaluate(
        scene: &Scene,
        path: FullPath,
        domain: &PathDomain,
        test_edges: &[usize],
        rays: &mut LocalRayCount,
    ) -> Option<MltPath> {
        let x = &path.vertices;
        if x.len() < 2 || !domain.contains(x) || x[x.len() - 1].kind != VertexKind::Camera {
            return None;
        }
        let (f, p_raster) = path.unoccluded_contribution(scene)?;
        let fstar = f.luminance() as f64;
        let (lo, hi) = domain.raster;
        let inside = p_raster.x >= lo.x && p_raster.y >= lo.y && p_raster.x < hi.x && p_raster.y < hi.y;
        if !inside || !(fstar > 0.0) || !f.is_finite() || f.has_negative() {
            return None;
        }
        for &e in test_edges {
            if !path.edges_visible(scene, e..e + 1, rays) {
                return None;
            }
        }
        let densities = path.reduced_densities(scene);
        Some(MltPath {
            densities,
            path,
            f,
            p_raster,
            fstar,
        })
    }

    /// The value to splat for this path recorded with weight `w`: w · f(x̄)/f*(x̄).
    pub fn splat_value(&self, w: f64) -> Rgb {
        self.f * (w / self.fstar) as f32
    }
}
