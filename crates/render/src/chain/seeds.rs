//! Chain seeds drawn from a stream of weighted candidates, for a start-up whose candidates are
//! too many to keep (selective MLT's: every BDPT sample of its Monte Carlo pass offers the
//! paths it leaves to the chains). Each of the M chains keeps one candidate, replaced by the
//! n-th candidate with probability w_n / (w_1 + … + w_n): after the stream, chain j holds
//! candidate i with probability w_i / Σ w, independently of the other chains, as M draws
//! from [`super::driver::Bootstrap`]'s candidates would (thesis §11.3's start-up, whose b is
//! then Σ w / the number of samples). Memory: the candidates some chain holds, at most M.

use mcmc::Rng;

/// The reservoir of one candidate per chain.
#[derive(Debug)]
pub struct SeedReservoir<T> {
    /// Per chain, the index into `store` of its candidate (`u32::MAX`: none yet).
    slots: Vec<u32>,
    /// The candidates some chain holds, with how many chains hold each.
    store: Vec<Option<(T, u32)>>,
    /// Free entries of `store`.
    free: Vec<u32>,
    /// Σ w over the candidates offered.
    total: f64,
    /// Σ over the samples of (their candidates' Σ w)², for b's standard error.
    sample_squares: f64,
    /// Decides the replacements (offered in a fixed order, the result is reproducible).
    rng: Rng,
}

impl<T: Clone> SeedReservoir<T> {
    /// An empty reservoir for `chains` chains, its random stream from `seed`.
    pub fn new(chains: usize, seed: u64) -> SeedReservoir<T> {
        SeedReservoir {
            slots: vec![u32::MAX; chains],
            store: Vec::new(),
            free: Vec::new(),
            total: 0.0,
            sample_squares: 0.0,
            rng: Rng::new(seed, 0x5E1E_C7ED),
        }
    }

    /// Offers a candidate of weight `w` (ignored unless finite and positive).
    pub fn offer(&mut self, w: f64, item: T) {
        if !(w > 0.0 && w.is_finite()) {
            return;
        }
        self.total += w;
        let p = w / self.total;
        let m = self.slots.len();
        // The chains that take it: a Bernoulli(p) trial each, found by geometric skips.
        let (mut item, mut taken) = (Some(item), None::<u32>);
        let mut i = 0usize;
        loop {
            if p < 1.0 {
                let u = self.rng.uniform_f64();
                let skip = ((1.0 - u).ln() / (-p).ln_1p()).floor();
                if !(skip < (m - i) as f64) {
                    break;
                }
                i += skip as usize;
            }
            if i >= m {
                break;
            }
            let index = match (taken, item.take()) {
                (Some(index), _) => index,
                (None, item) => *taken.insert(self.insert(item.expect("inserted once"))),
            };
            self.release(self.slots[i]);
            self.slots[i] = index;
            if let Some((_, n)) = &mut self.store[index as usize] {
                *n += 1;
            }
            i += 1;
        }
    }

    /// Records one sample's Σ w (every sample, those without candidates included, counts
    /// through `samples` in [`Self::b`]).
    pub fn add_sample_total(&mut self, w: f64) {
        if w.is_finite() {
            self.sample_squares += w * w;
        }
    }

    /// Σ w of the candidates offered.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// b = Σ w / `samples` and its standard error, over `samples` samples in all.
    pub fn b(&self, samples: u64) -> (f64, f64) {
        if samples == 0 {
            return (0.0, 0.0);
        }
        let n = samples as f64;
        let b = self.total / n;
        let var = if samples > 1 {
            ((self.sample_squares - n * b * b) / (n - 1.0)).max(0.0)
        } else {
            0.0
        };
        (b, (var / n).sqrt())
    }

    /// Every chain's candidate, in chain order (empty if none was offered).
    pub fn seeds(&self) -> Vec<T> {
        if self.total <= 0.0 {
            return Vec::new();
        }
        self.slots
            .iter()
            .filter_map(|&s| self.store.get(s as usize)?.as_ref().map(|(t, _)| t.clone()))
            .collect()
    }

    fn insert(&mut self, item: T) -> u32 {
        match self.free.pop() {
            Some(i) => {
                self.store[i as usize] = Some((item, 0));
                i
            }
            None => {
                self.store.push(Some((item, 0)));
                (self.store.len() - 1) as u32
            }
        }
    }

    fn release(&mut self, index: u32) {
        let Some(entry) = self.store.get_mut(index as usize) else {
            return;
        };
        if let Some((_, n)) = entry {
            *n -= 1;
            if *n == 0 {
                *entry = None;
                self.free.push(index);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each chain's candidate is distributed ∝ w: over many chains, the share holding each
    /// candidate is its weight's share within binomial error (4σ).
    #[test]
    fn seeds_are_drawn_in_proportion_to_weight() {
        let weights = [5.0, 0.5, 1e-3, 20.0, 3.0, 0.0, 1.5];
        let total: f64 = weights.iter().sum();
        let m = 200_000;
        let mut r = SeedReservoir::new(m, 9);
        for (i, &w) in weights.iter().enumerate() {
            r.offer(w, i);
        }
        let seeds = r.seeds();
        assert_eq!(seeds.len(), m);
        for (i, &w) in weights.iter().enumerate() {
            let p = w / total;
            let got = seeds.iter().filter(|&&s| s == i).count() as f64;
            let sigma = (m as f64 * p * (1.0 - p)).sqrt().max(1.0);
            assert!(
                (got - m as f64 * p).abs() < 4.0 * sigma,
                "candidate {i}: {got} of {m}, expected {}",
                m as f64 * p
            );
        }
        // Only the candidates some chain holds are kept.
        assert!(r.store.iter().flatten().count() <= weights.len());
    }

    #[test]
    fn b_is_the_mean_weight_per_sample() {
        let mut r = SeedReservoir::new(4, 1);
        for w in [1.0, 3.0] {
            r.offer(w, ());
            r.add_sample_total(w);
        }
        let (b, se) = r.b(4);
        assert_eq!(b, 1.0);
        // Samples 1, 3, 0, 0: variance (1 + 9 − 4·1) / 3 = 2.
        assert!((se - (2.0f64 / 4.0).sqrt()).abs() < 1e-12);
        assert!(SeedReservoir::<()>::new(4, 1).seeds().is_empty());
    }
}
