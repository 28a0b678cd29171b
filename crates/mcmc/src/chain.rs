//! Discrete (finite-state) Markov chains: §2.2–2.3 and §5.1 of the notes.
//!
//! A chain is given by its row-stochastic transition matrix `P` with `P[i][j] = p_{i→j}`
//! (eq. 2.2). A distribution over states is a row vector `m`; one step maps it to `m·P`
//! (eq. 2.4 / 5.2), `n` steps to `m·Pⁿ`. The stationary distribution solves `π = π·P`
//! (eq. 5.3), and detailed balance is `π_i p_{i→j} = π_j p_{j→i}` (eq. 2.5, with the indices
//! of the notes' misprint corrected).

use crate::error::{McmcError, Result};
use crate::rng::Rng;

/// Tolerance on each row sum of a transition matrix.
pub const ROW_SUM_TOLERANCE: f64 = 1e-9;

/// A validated row-stochastic transition matrix (entries in `[0, 1]`, rows summing to 1 within
/// [`ROW_SUM_TOLERANCE`]).
#[derive(Clone, Debug, PartialEq)]
pub struct TransitionMatrix {
    n: usize,
    p: Vec<f64>,
}

/// Structural facts about a chain (from the graph of its non-zero transitions).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Classification {
    /// Communicating classes (strongly connected components), each sorted, in order of their
    /// smallest state.
    pub classes: Vec<Vec<usize>>,
    /// Indices into `classes` of the closed classes (no transition leaves them).
    pub closed: Vec<usize>,
    /// The period of each class (gcd of its cycle lengths; 1 = aperiodic).
    pub periods: Vec<usize>,
}

impl Classification {
    /// True if the whole chain is one communicating class.
    pub fn is_irreducible(&self) -> bool {
        self.classes.len() == 1
    }
    /// True if the chain is irreducible and its period is 1 (ergodic: `m·Pⁿ → π` for every m).
    pub fn is_ergodic(&self) -> bool {
        self.is_irreducible() && self.periods[0] == 1
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl TransitionMatrix {
    /// Validates and builds a matrix from its rows.
    pub fn new(rows: Vec<Vec<f64>>) -> Result<Self> {
        let n = rows.len();
        if n == 0 {
            return Err(McmcError::EmptyMatrix);
        }
        let mut p = Vec::with_capacity(n * n);
        for (i, row) in rows.iter().enumerate() {
            if row.len() != n {
                return Err(McmcError::NotSquare {
                    row: i,
                    len: row.len(),
                    expected: n,
                });
            }
            p.extend_from_slice(row);
        }
        Self::from_flat(n, p)
    }

    /// Validates and builds an `n×n` matrix from row-major entries.
    pub fn from_flat(n: usize, p: Vec<f64>) -> Result<Self> {
        if n == 0 {
            return Err(McmcError::EmptyMatrix);
        }
        if p.len() != n * n {
            return Err(McmcError::NotSquare {
                row: p.len() / n,
                len: p.len() % n,
                expected: n,
            });
        }
        for i in 0..n {
            let row = &p[i * n..(i + 1) * n];
            for (j, &v) in row.iter().enumerate() {
                if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                    return Err(McmcError::InvalidEntry {
                        row: i,
                        col: j,
                        value: v,
                    });
                }
            }
            let sum: f64 = row.iter().sum();
            if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                return Err(McmcError::NotStochastic { row: i, sum });
            }
        }
        Ok(TransitionMatrix { n, p })
    }

    /// The random walk on the `n×n` torus of §5.1: from each vertex, move to one of its four
    /// neighbours (wrapping around) or stay, each with probability 1/5. Vertex `(r, c)` is
    /// state `r·n + c`. For `n < 3` some of the five moves coincide and their probabilities add.
    pub fn torus_walk(n: usize) -> Result<Self> {
        if n == 0 {
            return Err(McmcError::InvalidArgument("torus size must be ≥ 1".into()));
        }
        let size = n * n;
        let mut p = vec![0.0; size * size];
        for r in 0..n {
            for c in 0..n {
                let from = r * n + c;
                let moves = [
                    (r, c),
                    ((r + 1) % n, c),
                    ((r + n - 1) % n, c),
                    (r, (c + 1) % n),
                    (r, (c + n - 1) % n),
                ];
                for (rr, cc) in moves {
                    p[from * size + rr * n + cc] += 0.2;
                }
            }
        }
        Self::from_flat(size, p)
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (a validated matrix has at least one state).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// `p_{i→j}`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.p[i * self.n + j]
    }

    /// Row `i`: the distribution of the next state given the current state `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.p[i * self.n..(i + 1) * self.n]
    }

    /// Checks that `m` is a distribution over this chain's states.
    pub fn check_distribution(&self, m: &[f64]) -> Result<()> {
        if m.len() != self.n {
            return Err(McmcError::InvalidDistribution(format!(
                "length {} for a chain of {} states",
                m.len(),
                self.n
            )));
        }
        if let Some(v) = m.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(McmcError::InvalidDistribution(format!("entry {v}")));
        }
        let s: f64 = m.iter().sum();
        if (s - 1.0).abs() > 1e-9 {
            return Err(McmcError::InvalidDistribution(format!("sums to {s}")));
        }
        Ok(())
    }

    /// One step: `m·P` (eq. 2.4 of the notes; eq. 5.2 in the discrete case).
    pub fn step(&self, m: &[f64]) -> Result<Vec<f64>> {
        self.check_distribution(m)?;
        Ok(self.step_unchecked(m))
    }

    fn step_unchecked(&self, m: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        for (i, &mi) in m.iter().enumerate() {
            if mi == 0.0 {
                continue;
            }
            for (o, &pij) in out.iter_mut().zip(self.row(i)) {
                *o += mi * pij;
            }
        }
        out
    }

    /// The `steps`-step distribution `m·Pⁿ` (eq. 5.4 is `[1, 0]·P²` for the sleep example).
    pub fn n_step(&self, m: &[f64], steps: usize) -> Result<Vec<f64>> {
        self.check_distribution(m)?;
        let mut cur = m.to_vec();
        for _ in 0..steps {
            cur = self.step_unchecked(&cur);
        }
        Ok(cur)
    }

    /// The distributions `m, m·P, …, m·Pⁿ` (`steps + 1` vectors).
    pub fn distributions(&self, m: &[f64], steps: usize) -> Result<Vec<Vec<f64>>> {
        self.check_distribution(m)?;
        let mut out = Vec::with_capacity(steps + 1);
        out.push(m.to_vec());
        for k in 0..steps {
            let next = self.step_unchecked(&out[k]);
            out.push(next);
        }
        Ok(out)
    }

    /// Communicating classes, which of them are closed, and their periods.
    ///
    /// Classes are found by reachability on the graph with an edge `i→j` wherever
    /// `p_{i→j} > 0`; the period of a class is the gcd over its internal edges `u→v` of
    /// `level(u) + 1 − level(v)`, with `level` the BFS depth from the class's first state.
    pub fn classify(&self) -> Classification {
        let n = self.n;
        // reach[i][j]: j reachable from i in ≥ 0 steps (BFS from each state; n is small).
        let mut reach = vec![vec![false; n]; n];
        for (s, reach_s) in reach.iter_mut().enumerate() {
            let mut stack = vec![s];
            reach_s[s] = true;
            while let Some(u) = stack.pop() {
                for (v, r) in reach_s.iter_mut().enumerate() {
                    if self.get(u, v) > 0.0 && !*r {
                        *r = true;
                        stack.push(v);
                    }
                }
            }
        }
        let mut class_of = vec![usize::MAX; n];
        let mut classes: Vec<Vec<usize>> = Vec::new();
        for i in 0..n {
            if class_of[i] != usize::MAX {
                continue;
            }
            let members: Vec<usize> = (0..n).filter(|&j| reach[i][j] && reach[j][i]).collect();
            for &j in &members {
                class_of[j] = classes.len();
            }
            classes.push(members);
        }
        let closed = (0..classes.len())
            .filter(|&c| {
                classes[c]
                    .iter()
                    .all(|&u| (0..n).all(|v| self.get(u, v) == 0.0 || class_of[v] == c))
            })
            .collect();
        let periods = classes
            .iter()
            .enumerate()
            .map(|(c, members)| {
                let mut level = vec![usize::MAX; n];
                level[members[0]] = 0;
                let mut queue = std::collections::VecDeque::from([members[0]]);
                let mut g = 0usize;
                while let Some(u) = queue.pop_front() {
                    for v in 0..n {
                        if self.get(u, v) > 0.0 && class_of[v] == c {
                            if level[v] == usize::MAX {
                                level[v] = level[u] + 1;
                                queue.push_back(v);
                            } else {
                                g = gcd(g, (level[u] + 1).abs_diff(level[v]));
                            }
                        }
                    }
                }
                // A class with no internal cycle (a single transient state without a
                // self-loop) has no period; report 0 there.
                g
            })
            .collect();
        Classification {
            classes,
            closed,
            periods,
        }
    }

    /// True if every state can reach every other state (§2.2 "连通/不可约").
    pub fn is_irreducible(&self) -> bool {
        self.classify().is_irreducible()
    }

    /// True if the chain is irreducible with period 1.
    pub fn is_ergodic(&self) -> bool {
        self.classify().is_ergodic()
    }

    /// The stationary distribution π with `π = π·P` and `Σπ = 1` (eq. 5.3), solved exactly:
    /// `π(P − I) = 0` with one equation replaced by `Σπ = 1`, by Gaussian elimination with
    /// partial pivoting.
    ///
    /// A finite chain has a unique stationary distribution exactly when it has one closed
    /// communicating class; otherwise this returns [`McmcError::NoUniqueStationary`]. (A
    /// periodic chain does have a unique π, but `m·Pⁿ` does not converge to it: check
    /// [`Classification::is_ergodic`] for that.)
    pub fn stationary(&self) -> Result<Vec<f64>> {
        let class = self.classify();
        if class.closed.len() != 1 {
            return Err(McmcError::NoUniqueStationary {
                closed_classes: class.closed.len(),
            });
        }
        let n = self.n;
        // Row r of A is the equation Σ_i π_i (p_{i→r} − δ_{ir}) = 0, i.e. A = (P − I)ᵀ.
        let mut a = vec![vec![0.0; n + 1]; n];
        for (r, row) in a.iter_mut().enumerate() {
            for (i, cell) in row.iter_mut().take(n).enumerate() {
                *cell = self.get(i, r) - if i == r { 1.0 } else { 0.0 };
            }
        }
        // The n equations sum to 0, so one is redundant: replace the last by Σπ = 1.
        a[n - 1] = vec![1.0; n + 1];
        let x = solve_augmented(a)?;
        // Clean round-off: tiny negatives to 0, renormalise.
        let mut pi: Vec<f64> = x.into_iter().map(|v| v.max(0.0)).collect();
        let s: f64 = pi.iter().sum();
        pi.iter_mut().for_each(|v| *v /= s);
        Ok(pi)
    }

    /// The worst violation of detailed balance, `max_{i,j} |π_i p_{i→j} − π_j p_{j→i}|`
    /// (eq. 2.5 with corrected indices; eq. 5.5 in the discrete case). Zero for a reversible
    /// chain.
    pub fn detailed_balance_violation(&self, pi: &[f64]) -> Result<f64> {
        self.check_distribution(pi)?;
        let mut worst: f64 = 0.0;
        for i in 0..self.n {
            for j in (i + 1)..self.n {
                worst = worst.max((pi[i] * self.get(i, j) - pi[j] * self.get(j, i)).abs());
            }
        }
        Ok(worst)
    }

    /// Draws the next state from `state`.
    pub fn sample_next(&self, state: usize, rng: &mut Rng) -> usize {
        let row = self.row(state);
        let u = rng.uniform_f64();
        let mut acc = 0.0;
        for (j, &p) in row.iter().enumerate() {
            acc += p;
            if u < acc {
                return j;
            }
        }
        row.iter().rposition(|&p| p > 0.0).unwrap_or(state)
    }

    /// A trajectory `x_0 = start, x_1, …, x_steps` (`steps + 1` states).
    pub fn sample_trajectory(&self, start: usize, steps: usize, rng: &mut Rng) -> Result<Vec<usize>> {
        if start >= self.n {
            return Err(McmcError::InvalidArgument(format!(
                "start state {start} ≥ number of states {}",
                self.n
            )));
        }
        let mut out = Vec::with_capacity(steps + 1);
        let mut x = start;
        out.push(x);
        for _ in 0..steps {
            x = self.sample_next(x, rng);
            out.push(x);
        }
        Ok(out)
    }
}

/// Solves an `n × (n+1)` augmented system by Gaussian elimination with partial pivoting.
fn solve_augmented(mut a: Vec<Vec<f64>>) -> Result<Vec<f64>> {
    let n = a.len();
    for col in 0..n {
        let (piv, best) = (col..n)
            .map(|r| (r, a[r][col].abs()))
            .fold((col, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        if best < 1e-13 {
            return Err(McmcError::Singular { pivot: best });
        }
        a.swap(col, piv);
        let (upper, lower) = a.split_at_mut(col + 1);
        let pivot_row = &upper[col];
        for row in lower.iter_mut() {
            let factor = row[col] / pivot_row[col];
            if factor != 0.0 {
                for (x, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= factor * p;
                }
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = ((r + 1)..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (a[r][n] - s) / a[r][r];
    }
    Ok(x)
}

/// Number of states with non-zero probability in `m` (e.g. the vertices reachable after n
/// steps of the torus walk: 5 after one step, 13 after two).
pub fn support_size(m: &[f64]) -> usize {
    m.iter().filter(|&&v| v > 0.0).count()
}

/// Total-variation distance `½ Σ |p_i − q_i|`.
pub fn total_variation(p: &[f64], q: &[f64]) -> f64 {
    0.5 * p.iter().zip(q).map(|(a, b)| (a - b).abs()).sum::<f64>()
}

/// Running frequencies of state `state` along a trajectory: entry `t` is the fraction of
/// `x_0..=x_t` equal to `state`.
pub fn running_frequency(trajectory: &[usize], state: usize) -> Vec<f64> {
    let mut count = 0usize;
    trajectory
        .iter()
        .enumerate()
        .map(|(t, &x)| {
            if x == state {
                count += 1;
            }
            count as f64 / (t + 1) as f64
        })
        .collect()
}
