//! The state of a path-space MLT chain in a checkpoint (see
//! [`crate::chain::checkpoint`] for the container): its random stream, its
//! statistics and its current path x̄.
//!
//! A path is stored vertex by vertex with everything a [`Vertex`] holds except its BSDF: kind
//! (and which light), position, normals, throughput, delta flag, densities, and for surface
//! vertices the whole [`SurfaceInteraction`] (position, normal, uv, tangents, shading frame,
//! wo, t, primitive), and its medium (with a medium vertex's direction to its predecessor), all
//! bit for bit. On resume the BSDF is rebuilt by the vertex's material
//! at that interaction — the same function of the same numbers the tracer called, so the
//! rebuilt vertex equals the saved one — and the path is re-evaluated by [`MltPath::evaluate`]
//! (f, raster point, f*, the reduced densities). No ray is traced but in scenes with media
//! (for the edges' transmittance): the saved edges were
//! visible. The re-evaluated f is checked against the saved one (relative 1e-3 per channel,
//! the raster point to 1e-3 pixels); a chain whose path fails the check (a scene that changed
//! in a way its hash missed) restarts from its bootstrap seed, and the render counts it
//! (`MltStats::resume_reseeded`).

use super::state::{MltPath, PathDomain};
use super::{MltChain, MutationCounts};
use crate::bsdf::TransportMode;
use crate::chain::checkpoint::{StateError, StateReader, StateWriter};
use crate::interaction::{Shading, SurfaceInteraction};
use crate::path::full::FullPath;
use crate::path::{Vertex, VertexKind};
use crate::scene::{LocalRayCount, Scene};

/// Relative tolerance of the re-evaluated f/f* against the saved one.
const F_TOLERANCE: f32 = 1e-3;

/// Writes `chain`'s state (between steps).
pub fn write_chain(chain: &MltChain, w: &mut StateWriter) {
    w.rng(&chain.rng);
    for c in &chain.counts {
        w.u64(c.proposed);
        w.u64(c.accepted);
        w.f64(c.acceptance_sum);
    }
    w.u64(chain.lengths.len() as u64);
    chain.lengths.iter().for_each(|&l| w.u64(l));
    let x = &chain.state;
    w.rgb(x.f);
    w.vec2(x.p_raster);
    w.u64(x.vertices().len() as u64);
    for v in x.vertices() {
        write_vertex(v, w);
    }
}

fn write_vertex(v: &Vertex, w: &mut StateWriter) {
    match v.kind {
        VertexKind::Camera => w.u8(0),
        VertexKind::Light { light: Some(l) } => {
            w.u8(1);
            w.u32(l);
        }
        VertexKind::Light { light: None } => w.u8(2),
        VertexKind::Surface => w.u8(3),
        VertexKind::Medium => w.u8(4),
    }
    w.vec3(v.p);
    w.vec3(v.ng);
    w.vec3(v.ns);
    w.rgb(v.beta);
    w.bool(v.delta);
    w.f32(v.pdf_fwd);
    w.f32(v.pdf_rev);
    w.bool(v.si.is_some());
    if let Some(si) = &v.si {
        w.vec3(si.p);
        w.vec3(si.n);
        w.vec2(si.uv);
        w.vec3(si.dpdu);
        w.vec3(si.dpdv);
        w.vec3(si.shading.n);
        w.vec3(si.shading.dpdu);
        w.vec3(si.wo);
        w.f32(si.t);
        w.u32(si.prim);
    }
    w.bool(v.bsdf.is_some());
    // The medium it is in (u32::MAX: vacuum), and a medium vertex's direction to its
    // predecessor (its phase function is the medium's).
    w.u32(v.medium.unwrap_or(u32::MAX));
    if v.kind == VertexKind::Medium {
        w.vec3(v.wo);
    }
}

fn read_vertex(scene: &Scene, r: &mut StateReader) -> Result<Vertex, StateError> {
    let bad = |m: String| StateError(format!("chain state: {m}"));
    let kind = match r.u8()? {
        0 => VertexKind::Camera,
        1 => {
            let l = r.u32()?;
            if l as usize >= scene.lights.len() {
                return Err(bad(format!("light {l} of {} lights", scene.lights.len())));
            }
            VertexKind::Light { light: Some(l) }
        }
        2 => VertexKind::Light { light: None },
        3 => VertexKind::Surface,
        4 => VertexKind::Medium,
        k => return Err(bad(format!("unknown vertex kind {k}"))),
    };
    let (p, ng, ns) = (r.vec3()?, r.vec3()?, r.vec3()?);
    let beta = r.rgb()?;
    let delta = r.bool()?;
    let (pdf_fwd, pdf_rev) = (r.f32()?, r.f32()?);
    let si = if r.bool()? {
        let (p, n, uv) = (r.vec3()?, r.vec3()?, r.vec2()?);
        let (dpdu, dpdv) = (r.vec3()?, r.vec3()?);
        let shading = Shading {
            n: r.vec3()?,
            dpdu: r.vec3()?,
        };
        let (wo, t, prim) = (r.vec3()?, r.f32()?, r.u32()?);
        if prim as usize >= scene.prims.len() {
            return Err(bad(format!("primitive {prim} of {}", scene.prims.len())));
        }
        Some(SurfaceInteraction {
            p,
            n,
            uv,
            dpdu,
            dpdv,
            shading,
            wo,
            t,
            prim,
        })
    } else {
        None
    };
    let bsdf = if r.bool()? {
        let si = si.ok_or_else(|| bad("a BSDF without a surface".into()))?;
        let material = scene.primitive(&si).material;
        let bsdf = material.and_then(|m| scene.materials.get(m as usize)?.bsdf(&si, TransportMode::Radiance));
        Some(bsdf.ok_or_else(|| bad(format!("primitive {} has no material with a BSDF", si.prim)))?)
    } else {
        None
    };
    let medium = match r.u32()? {
        u32::MAX => None,
        m if (m as usize) < scene.media.len() => Some(m),
        m => return Err(bad(format!("medium {m} of {} media", scene.media.len()))),
    };
    let (phase, wo) = match (kind, medium) {
        (VertexKind::Medium, Some(m)) => (Some(scene.media[m as usize].phase), r.vec3()?),
        (VertexKind::Medium, None) => return Err(bad("a medium vertex in no medium".into())),
        _ => (None, crate::geometry::Vec3::ZERO),
    };
    Ok(Vertex {
        kind,
        p,
        ng,
        ns,
        si,
        bsdf,
        beta,
        delta,
        pdf_fwd,
        pdf_rev,
        medium,
        phase,
        wo,
    })
}

/// The saved path, rebuilt and re-evaluated; `None` if it is no longer a valid state (its f
/// differs from the saved one: module docs).
fn read_path(scene: &Scene, domain: &PathDomain, r: &mut StateReader) -> Result<Option<MltPath>, StateError> {
    let (f, p_raster) = (r.rgb()?, r.vec2()?);
    let n = r.count(60)?;
    if n > domain.max_edges + 1 {
        return Err(StateError(format!(
            "chain state: a path of {n} vertices, longer than the maximum depth allows"
        )));
    }
    let vertices = (0..n).map(|_| read_vertex(scene, r)).collect::<Result<Vec<_>, _>>()?;
    let mut rays = LocalRayCount::default();
    let Some(x) = MltPath::evaluate(scene, FullPath { vertices }, domain, &[], &mut rays) else {
        return Ok(None);
    };
    let close = |a: f32, b: f32| (a - b).abs() <= F_TOLERANCE * a.abs().max(b.abs());
    let same_f = x.f.to_array().into_iter().zip(f.to_array()).all(|(a, b)| close(a, b));
    let same_p = (x.p_raster - p_raster).abs().max_element() <= 1e-3;
    Ok((same_f && same_p).then_some(x))
}

/// A chain of a state written by [`write_chain`]: `Ok((chain, true))` if its path was rebuilt,
/// `Ok((chain, false))` if the path failed its check and the chain restarts at `seed` (keeping
/// its random stream and counts).
pub fn read_chain<'a>(
    scene: &Scene,
    chain: MltChain<'a>,
    seed: &MltPath,
    r: &mut StateReader,
) -> Result<(MltChain<'a>, bool), StateError> {
    let mut chain = chain;
    chain.rng = r.rng()?;
    for c in chain.counts.iter_mut() {
        *c = MutationCounts {
            proposed: r.u64()?,
            accepted: r.u64()?,
            acceptance_sum: r.f64()?,
        };
    }
    let n = r.count(8)?;
    chain.lengths = (0..n).map(|_| r.u64()).collect::<Result<_, _>>()?;
    let path = read_path(scene, &chain.domain, r)?;
    if !r.is_at_end() {
        return Err(StateError("chain state: trailing bytes after a chain".into()));
    }
    let rebuilt = path.is_some();
    chain.state = path.unwrap_or_else(|| seed.clone());
    chain.weights = None;
    Ok((chain, rebuilt))
}
