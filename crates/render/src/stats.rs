//! What a render did: the statistics every integrator reports, which partial films and
//! checkpoints carry (a module of its own, below both the film and the integrators).

/// What a render did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RenderStats {
    /// Camera samples taken (pixel samples).
    pub samples: u64,
    /// Samples per pixel completed.
    pub spp: u64,
    /// Rays traced (closest hit + occlusion).
    pub rays: u64,
    /// Closest-hit rays.
    pub intersect_rays: u64,
    /// Occlusion rays.
    pub shadow_rays: u64,
    /// Wall time of the sampling, seconds.
    pub elapsed_seconds: f64,
    /// Samples that were NaN, infinite or negative and were not added.
    pub nan_or_inf_samples: u64,
    /// True if the render stopped early because of an interruption.
    pub interrupted: bool,
    /// The first few NaN/Inf/negative samples: pixel, sample index and path description.
    pub nan_or_inf_examples: Vec<String>,
    /// Share of the image's luminance carried by paths of each depth (index = number of
    /// scattering vertices, pbrt-v3's depth).
    pub depth_share: Vec<f64>,
    /// Metropolis integrators: why the chains made no mutation (too short a budget, an
    /// interrupt), and what the image holds instead (the bootstrap's estimate); `None` when
    /// they ran, or when nothing carried light (a black image for a real reason).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chains_not_started: Option<String>,
}

impl RenderStats {
    /// The factor that turns the film's splat sums into an estimate: pixels over the camera
    /// samples taken (1/spp for a complete render; 0 if nothing was rendered).
    pub fn splat_scale(&self, pixels: u64) -> f64 {
        if self.samples > 0 {
            pixels as f64 / self.samples as f64
        } else {
            0.0
        }
    }
}

/// Adds another render's counts: samples, spp, rays, NaN/Inf samples and elapsed seconds
/// (total compute time) add up; `interrupted` if either was; the first reason the chains did
/// not start is kept; the depth shares are averaged weighted by samples.
impl std::ops::AddAssign<&RenderStats> for RenderStats {
    fn add_assign(&mut self, s: &RenderStats) {
        let n = self.samples + s.samples;
        if self.depth_share.len() < s.depth_share.len() {
            self.depth_share.resize(s.depth_share.len(), 0.0);
        }
        for (i, d) in self.depth_share.iter_mut().enumerate() {
            let theirs = s.depth_share.get(i).copied().unwrap_or(0.0);
            *d = if n > 0 {
                (*d * self.samples as f64 + theirs * s.samples as f64) / n as f64
            } else {
                0.0
            };
        }
        self.samples = n;
        self.spp += s.spp;
        self.rays += s.rays;
        self.intersect_rays += s.intersect_rays;
        self.shadow_rays += s.shadow_rays;
        self.elapsed_seconds += s.elapsed_seconds;
        self.nan_or_inf_samples += s.nan_or_inf_samples;
        let room = MAX_BAD_SAMPLE_NOTES.saturating_sub(self.nan_or_inf_examples.len());
        self.nan_or_inf_examples
            .extend(s.nan_or_inf_examples.iter().take(room).cloned());
        self.interrupted |= s.interrupted;
        if self.chains_not_started.is_none() {
            self.chains_not_started.clone_from(&s.chains_not_started);
        }
    }
}

/// How many NaN/Inf/negative samples are described (per tile and per render).
pub const MAX_BAD_SAMPLE_NOTES: usize = 8;
