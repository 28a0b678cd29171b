//! Piecewise-constant 1D and 2D distributions (pbrt-v3 §13.3, §13.6.7), for light selection by
//! power and environment-map importance sampling.

/// A piecewise-constant density on [0, 1] with `n` equal bins, sampled by inversion of its CDF.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    func: Vec<f32>,
    cdf: Vec<f32>,
    func_int: f32,
}

impl Distribution1D {
    /// From non-negative bin values (negative or NaN are treated as zero). An all-zero function
    /// becomes uniform, as in pbrt-v3.
    pub fn new(values: &[f32]) -> Distribution1D {
        let n = values.len().max(1);
        let func: Vec<f32> = if values.is_empty() {
            vec![0.0]
        } else {
            values
                .iter()
                .map(|&v| if v.is_finite() && v > 0.0 { v } else { 0.0 })
                .collect()
        };
        let mut cdf = vec![0.0f32; n + 1];
        let mut acc = 0.0f64;
        for i in 0..n {
            acc += func[i] as f64 / n as f64;
            cdf[i + 1] = acc as f32;
        }
        let func_int = acc as f32;
        if func_int == 0.0 {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f32 / n as f32;
            }
        } else {
            for c in cdf.iter_mut() {
                *c /= func_int;
            }
        }
        cdf[n] = 1.0;
        Distribution1D { func, cdf, func_int }
    }
    /// Number of bins.
    pub fn count(&self) -> usize {
        self.func.len()
    }
    /// The integral of the function over [0, 1].
    pub fn integral(&self) -> f32 {
        self.func_int
    }
    /// Value of bin `i`.
    pub fn value(&self, i: usize) -> f32 {
        self.func[i]
    }
    /// The probability of choosing bin `i` by [`Self::sample_discrete`].
    pub fn discrete_pdf(&self, i: usize) -> f32 {
        if self.func_int == 0.0 {
            return 1.0 / self.count() as f32;
        }
        self.func[i] / (self.func_int * self.count() as f32)
    }
    fn find_bin(&self, u: f32) -> usize {
        // Largest index i with cdf[i] <= u, clamped to a valid bin.
        let i = self.cdf.partition_point(|&c| c <= u);
        i.saturating_sub(1).min(self.count() - 1)
    }
    /// Chooses a bin with probability proportional to its value; returns (bin, probability,
    /// the sample remapped to [0, 1) within the bin).
    pub fn sample_discrete(&self, u: f32) -> (usize, f32, f32) {
        let i = self.find_bin(u);
        let width = self.cdf[i + 1] - self.cdf[i];
        let u_remapped = if width > 0.0 {
            ((u - self.cdf[i]) / width).clamp(0.0, super::ONE_MINUS_EPSILON)
        } else {
            0.5
        };
        (i, self.discrete_pdf(i), u_remapped)
    }
    /// Samples a continuous x ∈ [0, 1); returns (x, pdf(x), bin).
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let i = self.find_bin(u);
        let width = self.cdf[i + 1] - self.cdf[i];
        let du = if width > 0.0 { (u - self.cdf[i]) / width } else { 0.0 };
        let pdf = if self.func_int > 0.0 {
            self.func[i] / self.func_int
        } else {
            1.0
        };
        let x = ((i as f32 + du) / self.count() as f32).min(super::ONE_MINUS_EPSILON);
        (x, pdf, i)
    }
    /// The density of [`Self::sample_continuous`] at x.
    pub fn pdf_continuous(&self, x: f32) -> f32 {
        let i = ((x * self.count() as f32) as usize).min(self.count() - 1);
        if self.func_int > 0.0 {
            self.func[i] / self.func_int
        } else {
            1.0
        }
    }
}

/// A piecewise-constant 2D density on [0, 1]², sampled as a marginal in v and conditionals in u.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// From `nu × nv` values stored row by row (`values[v * nu + u]`).
    pub fn new(values: &[f32], nu: usize, nv: usize) -> Distribution2D {
        let conditional: Vec<Distribution1D> = (0..nv)
            .map(|v| Distribution1D::new(&values[v * nu..(v + 1) * nu]))
            .collect();
        let marginal_values: Vec<f32> = conditional.iter().map(|c| c.integral()).collect();
        Distribution2D {
            conditional,
            marginal: Distribution1D::new(&marginal_values),
        }
    }
    /// Samples a point of [0, 1)² and its density.
    pub fn sample(&self, u: glam::Vec2) -> (glam::Vec2, f32) {
        let (v, pdf_v, iv) = self.marginal.sample_continuous(u.y);
        let (x, pdf_u, _) = self.conditional[iv].sample_continuous(u.x);
        (glam::Vec2::new(x, v), pdf_u * pdf_v)
    }
    /// The density of [`Self::sample`] at `p`.
    pub fn pdf(&self, p: glam::Vec2) -> f32 {
        let nu = self.conditional[0].count();
        let nv = self.marginal.count();
        let iu = ((p.x * nu as f32) as usize).min(nu - 1);
        let iv = ((p.y * nv as f32) as usize).min(nv - 1);
        if self.marginal.integral() == 0.0 {
            return 1.0;
        }
        self.conditional[iv].value(iu) / self.marginal.integral()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_probabilities_follow_values() {
        let d = Distribution1D::new(&[1.0, 3.0, 0.0, 4.0]);
        assert!((d.discrete_pdf(0) - 0.125).abs() < 1e-6);
        assert!((d.discrete_pdf(1) - 0.375).abs() < 1e-6);
        assert_eq!(d.discrete_pdf(2), 0.0);
        assert_eq!(d.sample_discrete(0.1).0, 0);
        assert_eq!(d.sample_discrete(0.2).0, 1);
        assert_eq!(d.sample_discrete(0.6).0, 3);
        assert_eq!(d.sample_discrete(0.9999).0, 3);
    }

    #[test]
    fn continuous_pdf_integrates_to_one() {
        let d = Distribution1D::new(&[0.5, 2.0, 1.0]);
        let n = 3000;
        let s: f32 = (0..n)
            .map(|i| d.pdf_continuous((i as f32 + 0.5) / n as f32))
            .sum::<f32>()
            / n as f32;
        assert!((s - 1.0).abs() < 1e-3);
        let (x, pdf, _) = d.sample_continuous(0.5);
        assert!((pdf - d.pdf_continuous(x)).abs() < 1e-5);
    }
}
