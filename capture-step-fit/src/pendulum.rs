//! The pendulum fit: one shared C and CoM offset b, a free start state per step.
//!
//! Model of step k (λ_k, rows i, τ_i = t_i − t_ref,k), per axis a ∈ {x, y}:
//!
//! ```text
//! position:  p_i = b_a + p0 cosh(Cτ_i) + (v0/C) sinh(Cτ_i)             (Eq. 14)
//! velocity:  v_i =       p0 C sinh(Cτ'_i) + v0 cosh(Cτ'_i),  τ' = τ − d   (Eq. 15)
//! ```
//!
//! with d the velocity column's delay (0 unless configured). For fixed (C, b) the
//! model is linear in every step's (p0, v0): those are solved in closed form (2 × 2
//! normal equations per step and axis, `nalgebra`), and Levenberg–Marquardt
//! (`levenberg-marquardt` crate) minimises the projected residual over (ln C, b_x,
//! b_y) — variable projection with Kaufman's Jacobian. Residuals are standardised by
//! a per-channel noise scale and weighted by iteratively reweighted least squares:
//! two passes of Huber weights (k = 1.345), then Tukey's bisquare (c = 4.685), which
//! gives the spikes after a support exchange (Fig. 5) weight zero. The start is the
//! best of a log-spaced grid over `c_range`, scored by the robust profile likelihood
//! Σ n_ch·ln s_ch (s_ch the MAD scale of channel ch's residuals), and the solver is kept
//! inside `c_range`.

use crate::FitOptions;
use crate::error::FitError;
use crate::log::Log;
use crate::segment::Step;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{Dyn, Matrix2, Matrix3, OMatrix, OVector, Owned, U3, Vector2, Vector3};

/// The four observed channels, in this order: x, ẋ, y, ẏ.
pub const CHANNELS: [&str; 4] = ["com_x", "com_vx", "com_y", "com_vy"];

/// Huber's constant (95 % efficiency under Gaussian noise).
pub const HUBER_K: f64 = 1.345;
/// Tukey's bisquare constant (95 % efficiency under Gaussian noise).
pub const TUKEY_C: f64 = 4.685;

/// A step's observations, relative to its time origin.
#[derive(Clone, Debug)]
pub(crate) struct StepData {
    /// τ = t − t_ref, s.
    pub tau: Vec<f64>,
    /// Observations per channel (x, ẋ, y, ẏ).
    pub obs: [Vec<f64>; 4],
}

impl StepData {
    pub fn new(step: &Step, log: &Log) -> Self {
        let rows = &log.samples[step.rows.clone()];
        let tau = rows.iter().map(|s| s.time - step.t_ref).collect();
        let obs = std::array::from_fn(|ch| rows.iter().map(|s| s.com[ch]).collect());
        StepData { tau, obs }
    }

    pub fn len(&self) -> usize {
        self.tau.len()
    }
}

/// The pendulum parameters of one step and axis: the state (p0, v0) at τ = 0,
/// relative to the pendulum base (the logged position minus the CoM offset).
pub type AxisStart = [f64; 2];

/// The shared parameters: ln C, b_x, b_y.
pub type Shared = [f64; 3];

/// (cosh x, sinh x) from one exponential (|x| stays below ~10 here; the absolute
/// error of sinh near 0 is that of exp, ~1e-16).
#[inline]
pub fn cosh_sinh(x: f64) -> (f64, f64) {
    let e = libm::exp(x);
    let inv = 1.0 / e;
    (0.5 * (e + inv), 0.5 * (e - inv))
}

/// Position and velocity of the pendulum `start` after `tau` seconds (Eqs. 14–15).
pub fn lipm(c: f64, start: AxisStart, tau: f64) -> [f64; 2] {
    let (ch, sh) = cosh_sinh(c * tau);
    [
        start[0] * ch + start[1] / c * sh,
        start[0] * c * sh + start[1] * ch,
    ]
}

/// Solves every step's (p0, v0) per axis for fixed shared parameters and weights.
#[allow(clippy::needless_range_loop)] // indexes parallel arrays (τ, observations, weights)
pub(crate) fn solve_starts(
    data: &[StepData],
    shared: &Shared,
    weights: &[[Vec<f64>; 4]],
    scales: &[f64; 4],
    delay: f64,
) -> Vec<[AxisStart; 2]> {
    let c = libm::exp(shared[0]);
    data.iter()
        .zip(weights)
        .map(|(d, w)| {
            std::array::from_fn(|axis| {
                let (pc, vc) = (2 * axis, 2 * axis + 1);
                let (sp2, sv2) = (scales[pc] * scales[pc], scales[vc] * scales[vc]);
                let mut normal = Matrix2::zeros();
                let mut rhs = Vector2::zeros();
                for i in 0..d.len() {
                    let (chp, shp) = cosh_sinh(c * d.tau[i]);
                    let row_p = Vector2::new(chp, shp / c);
                    let wp = w[pc][i] / sp2;
                    normal += wp * row_p * row_p.transpose();
                    rhs += wp * (d.obs[pc][i] - shared[1 + axis]) * row_p;
                    let (chv, shv) = if delay == 0.0 {
                        (chp, shp)
                    } else {
                        cosh_sinh(c * (d.tau[i] - delay))
                    };
                    let row_v = Vector2::new(c * shv, chv);
                    let wv = w[vc][i] / sv2;
                    normal += wv * row_v * row_v.transpose();
                    rhs += wv * d.obs[vc][i] * row_v;
                }
                match normal.cholesky() {
                    Some(ch) => {
                        let s = ch.solve(&rhs);
                        [s[0], s[1]]
                    }
                    None => [0.0, 0.0],
                }
            })
        })
        .collect()
}

/// Raw residuals (observation − model), per step and channel, in the log's units.
pub(crate) fn raw_residuals(
    data: &[StepData],
    shared: &Shared,
    starts: &[[AxisStart; 2]],
    delay: f64,
) -> Vec<[Vec<f64>; 4]> {
    let c = libm::exp(shared[0]);
    data.iter()
        .zip(starts)
        .map(|(d, st)| {
            let mut r: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(d.len()));
            for i in 0..d.len() {
                for axis in 0..2 {
                    let p = lipm(c, st[axis], d.tau[i])[0] + shared[1 + axis];
                    let v = lipm(c, st[axis], d.tau[i] - delay)[1];
                    r[2 * axis].push(d.obs[2 * axis][i] - p);
                    r[2 * axis + 1].push(d.obs[2 * axis + 1][i] - v);
                }
            }
            r
        })
        .collect()
}

type Residuals = OVector<f64, Dyn>;
type Jacobian = OMatrix<f64, Dyn, U3>;

/// The variable-projection least-squares problem over (ln C, b_x, b_y).
struct Projected<'a> {
    data: &'a [StepData],
    weights: &'a [[Vec<f64>; 4]],
    /// 1 for the steps in the objective, 0 for the steps rejected as a whole.
    step_mask: &'a [f64],
    scales: [f64; 4],
    delay: f64,
    shared: Shared,
    rows: usize,
    /// The search range of ln C (`FitOptions::c_range`): outside it the residuals are
    /// not evaluated, so the solver cannot leave it.
    ln_c_range: [f64; 2],
}

impl Projected<'_> {
    /// Whether the shared parameters are finite and ln C lies in its search range.
    fn admissible(&self) -> bool {
        self.shared.iter().all(|v| v.is_finite())
            && (self.ln_c_range[0]..=self.ln_c_range[1]).contains(&self.shared[0])
    }

    /// Standardised weighted residuals and, if asked, Kaufman's Jacobian.
    #[allow(clippy::needless_range_loop)] // indexes parallel arrays (τ, observations, weights)
    fn evaluate(&self, with_jacobian: bool) -> (Residuals, Option<Jacobian>) {
        let c = libm::exp(self.shared[0]);
        let starts = solve_starts(
            self.data,
            &self.shared,
            self.weights,
            &self.scales,
            self.delay,
        );
        let mut r = OVector::<f64, Dyn>::zeros(self.rows);
        let mut jac = with_jacobian.then(|| OMatrix::<f64, Dyn, U3>::zeros(self.rows));
        let mut offset = 0;
        // Scratch per step and axis: basis columns a1, a2 and derivative columns g (3).
        let mut a1 = Vec::new();
        let mut a2 = Vec::new();
        let mut g: [Vec<f64>; 3] = Default::default();
        for (k, ((d, w), st)) in self.data.iter().zip(self.weights).zip(&starts).enumerate() {
            let n = d.len();
            let mask = self.step_mask[k];
            for axis in 0..2 {
                let (pc, vc) = (2 * axis, 2 * axis + 1);
                let [p0, v0] = st[axis];
                a1.clear();
                a2.clear();
                for col in g.iter_mut() {
                    col.clear();
                }
                for (ch, sc) in [(pc, self.scales[pc]), (vc, self.scales[vc])] {
                    for i in 0..n {
                        let sw = mask * libm::sqrt(w[ch][i]) / sc;
                        let (model, basis, dmodel_dc) = if ch == pc {
                            let t = d.tau[i];
                            let (chv, shv) = cosh_sinh(c * t);
                            (
                                p0 * chv + v0 / c * shv + self.shared[1 + axis],
                                [chv, shv / c],
                                p0 * t * shv + v0 * (t * chv / c - shv / (c * c)),
                            )
                        } else {
                            let t = d.tau[i] - self.delay;
                            let (chv, shv) = cosh_sinh(c * t);
                            (
                                p0 * c * shv + v0 * chv,
                                [c * shv, chv],
                                p0 * (shv + c * t * chv) + v0 * t * shv,
                            )
                        };
                        r[offset] = sw * (d.obs[ch][i] - model);
                        if with_jacobian {
                            a1.push(sw * basis[0]);
                            a2.push(sw * basis[1]);
                            g[0].push(-sw * dmodel_dc * c);
                            let db = if ch == pc { -sw } else { 0.0 };
                            g[1].push(if axis == 0 { db } else { 0.0 });
                            g[2].push(if axis == 1 { db } else { 0.0 });
                        }
                        offset += 1;
                    }
                }
                if let Some(jac) = jac.as_mut() {
                    // Project the derivative columns onto the complement of the basis.
                    let dot =
                        |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(x, y)| x * y).sum::<f64>();
                    let gram =
                        Matrix2::new(dot(&a1, &a1), dot(&a1, &a2), dot(&a2, &a1), dot(&a2, &a2));
                    let chol = gram.cholesky();
                    let start = offset - 2 * n;
                    for (j, col) in g.iter().enumerate() {
                        let coef = match &chol {
                            Some(ch) => ch.solve(&Vector2::new(dot(&a1, col), dot(&a2, col))),
                            None => Vector2::zeros(),
                        };
                        for (k, value) in col.iter().enumerate() {
                            jac[(start + k, j)] = value - coef[0] * a1[k] - coef[1] * a2[k];
                        }
                    }
                }
            }
        }
        (r, jac)
    }
}

impl LeastSquaresProblem<f64, Dyn, U3> for Projected<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U3>;
    type ParameterStorage = Owned<f64, U3>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        self.shared = [x[0], x[1], x[2]];
    }

    fn params(&self) -> Vector3<f64> {
        Vector3::new(self.shared[0], self.shared[1], self.shared[2])
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        if !self.admissible() {
            return None;
        }
        let (r, _) = self.evaluate(false);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U3>> {
        if !self.admissible() {
            return None;
        }
        let (_, j) = self.evaluate(true);
        j.filter(|j| j.iter().all(|v| v.is_finite()))
    }
}

/// The median of the absolute values (0 for an empty slice).
pub(crate) fn median_abs(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.map(f64::abs).filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// 1/Φ⁻¹(3/4): turns a median absolute deviation into a Gaussian standard deviation.
pub(crate) const MAD_TO_STD: f64 = 1.482_602_218_505_602;

/// Smallest noise scale per channel, so that a noise-free log does not divide by zero.
const SCALE_FLOOR: [f64; 4] = [1e-7, 1e-6, 1e-7, 1e-6];

/// Noise scales from second differences within each step (robust, model-free):
/// for white noise of std s, x_{i+1} − 2x_i + x_{i−1} has std √6·s.
fn difference_scales(data: &[StepData]) -> [f64; 4] {
    std::array::from_fn(|ch| {
        let diffs = data.iter().flat_map(|d| {
            d.obs[ch]
                .windows(3)
                .map(|w| w[2] - 2.0 * w[1] + w[0])
                .collect::<Vec<_>>()
        });
        (MAD_TO_STD * median_abs(diffs) / libm::sqrt(6.0)).max(SCALE_FLOOR[ch])
    })
}

fn huber_weight(u: f64) -> f64 {
    if u.abs() <= HUBER_K {
        1.0
    } else {
        HUBER_K / u.abs()
    }
}

pub(crate) fn tukey_weight(u: f64) -> f64 {
    if u.abs() >= TUKEY_C {
        0.0
    } else {
        let q = 1.0 - (u / TUKEY_C) * (u / TUKEY_C);
        q * q
    }
}

/// The result of the pendulum fit.
#[derive(Clone, Debug)]
pub(crate) struct PendulumFit {
    pub shared: Shared,
    /// Covariance of (ln C, b_x, b_y).
    pub covariance: Matrix3<f64>,
    pub starts: Vec<[AxisStart; 2]>,
    pub weights: Vec<[Vec<f64>; 4]>,
    pub scales: [f64; 4],
    pub residuals: Vec<[Vec<f64>; 4]>,
    pub irls_iterations: usize,
    pub lm_evaluations: usize,
    /// The residual variance factor s² of the standardised weighted residuals.
    pub variance_factor: f64,
    /// Steps left out of the shared fit as a whole (their pendulum did not fit).
    pub step_rejected: Vec<bool>,
}

/// Fits (C, b) and every step's start state.
pub(crate) fn fit(data: &[StepData], options: &FitOptions) -> Result<PendulumFit, FitError> {
    let delay = options.velocity_delay;
    let rows: usize = data.iter().map(|d| 4 * d.len()).sum();
    let mut weights: Vec<[Vec<f64>; 4]> = data
        .iter()
        .map(|d| std::array::from_fn(|_| vec![1.0; d.len()]))
        .collect();
    let mut scales = difference_scales(data);

    // Start: a log-spaced grid over C. Each C is scored by the robust profile
    // likelihood Σ_ch n_ch·ln s_ch, with s_ch the MAD scale of channel ch's residuals
    // at that C: it compares fits whose misfit is far above the sensor noise (a robot
    // whose CoM is not quite a pendulum) without the bounded loss saturating, which
    // made every C look alike and sent the search to a bound of `c_range`.
    let (lo, hi) = (libm::log(options.c_range[0]), libm::log(options.c_range[1]));
    let grid = 40;
    let mut best = (f64::INFINITY, libm::log(2.0), scales);
    for k in 0..=grid {
        let lc = lo + (hi - lo) * k as f64 / grid as f64;
        let shared = [lc, 0.0, 0.0];
        let starts = solve_starts(data, &shared, &weights, &scales, delay);
        let res = raw_residuals(data, &shared, &starts, delay);
        let robust: [f64; 4] = std::array::from_fn(|ch| {
            (MAD_TO_STD * median_abs(res.iter().flat_map(|r| r[ch].iter().copied())))
                .max(SCALE_FLOOR[ch])
        });
        let score: f64 = (0..4)
            .map(|ch| {
                let n: usize = res.iter().map(|r| r[ch].len()).sum();
                n as f64 * libm::log(robust[ch])
            })
            .sum();
        if score < best.0 {
            best = (score, lc, robust);
        }
    }
    scales = best.2;
    let mut shared: Shared = [best.1, 0.0, 0.0];
    let mut evaluations = 0;
    let mut step_mask = vec![1.0; data.len()];
    let mut iterations = 0;
    let max_irls = 12;
    for iteration in 0..max_irls {
        iterations = iteration + 1;
        let problem = Projected {
            data,
            weights: &weights,
            step_mask: &step_mask,
            scales,
            delay,
            shared,
            rows,
            ln_c_range: [lo, hi],
        };
        let (problem, report) = LevenbergMarquardt::new().minimize(problem);
        evaluations += report.number_of_evaluations;
        let previous = shared;
        // A solver that stopped on a trial point it could not evaluate (outside the
        // range of C, or not finite) leaves that point in the problem: keep the last one.
        if problem.admissible() {
            shared = problem.shared;
        }
        let starts = solve_starts(data, &shared, &weights, &scales, delay);
        let res = raw_residuals(data, &shared, &starts, delay);
        scales = std::array::from_fn(|ch| {
            (MAD_TO_STD * median_abs(res.iter().flat_map(|r| r[ch].iter().copied())))
                .max(SCALE_FLOOR[ch])
        });
        let robust = if iteration < 2 {
            huber_weight
        } else {
            tukey_weight
        };
        for (w, r) in weights.iter_mut().zip(&res) {
            for ch in 0..4 {
                for (wi, ri) in w[ch].iter_mut().zip(&r[ch]) {
                    *wi = robust(ri / scales[ch]);
                }
            }
        }
        // Whole steps whose pendulum does not fit (e.g. the ZMP left the ankle while
        // the gait changed command): a step's mean squared standardised residual over
        // its rows with weight > 0, worst channel, more than 5 standard deviations of a χ²
        // mean above the median step's is left out of the shared fit.
        let previous_mask = step_mask.clone();
        if iteration >= 1 {
            let stats: Vec<f64> = weights
                .iter()
                .zip(&res)
                .map(|(w, r)| {
                    (0..4)
                        .map(|ch| {
                            let (sum, n) =
                                w[ch].iter().zip(&r[ch]).fold((0.0, 0.0), |a, (wi, ri)| {
                                    // Unweighted over the rows kept (w > 0).
                                    let u = ri / scales[ch];
                                    let kept = if *wi > 0.0 { 1.0 } else { 0.0 };
                                    (a.0 + kept * u * u, a.1 + kept)
                                });
                            if n > 0.0 { sum / n } else { 0.0 }
                        })
                        .fold(0.0, f64::max)
                })
                .collect();
            let mut sorted = stats.clone();
            sorted.sort_by(f64::total_cmp);
            let median = sorted.get(sorted.len() / 2).copied().unwrap_or(1.0);
            let mask: Vec<f64> = stats
                .iter()
                .zip(data)
                .map(|(q, d)| {
                    let limit = median * (1.0 + 5.0 * libm::sqrt(2.0 / d.len().max(1) as f64));
                    if *q > limit { 0.0 } else { 1.0 }
                })
                .collect();
            let rejected = mask.iter().filter(|m| **m == 0.0).count();
            step_mask = if 2 * rejected < mask.len() {
                mask
            } else {
                vec![1.0; data.len()]
            };
        }
        // Converged: ln C moved by less than 1e-7 (relative) and b by less than 1e-7 m,
        // and the same steps are in.
        let change = (0..3)
            .map(|i| (shared[i] - previous[i]).abs())
            .fold(0.0, f64::max);
        if iteration >= 3 && change < 1e-7 && step_mask == previous_mask {
            break;
        }
    }
    let problem = Projected {
        data,
        weights: &weights,
        step_mask: &step_mask,
        scales,
        delay,
        shared,
        rows,
        ln_c_range: [lo, hi],
    };
    let (r, jac) = problem.evaluate(true);
    let jac = jac.ok_or_else(|| FitError::Numerical("no Jacobian".into()))?;
    let n_eff = weights
        .iter()
        .zip(&step_mask)
        .filter(|(_, m)| **m > 0.0)
        .flat_map(|(w, _)| w.iter().flat_map(|c| c.iter()))
        .filter(|&&w| w > 0.0)
        .count();
    let params = 3 + 4 * step_mask.iter().filter(|m| **m > 0.0).count();
    if n_eff <= params {
        return Err(FitError::Numerical(format!(
            "{n_eff} samples with weight for {params} parameters"
        )));
    }
    let variance_factor = r.norm_squared() / (n_eff - params) as f64;
    let jtj: Matrix3<f64> = jac.transpose() * &jac;
    let covariance = jtj
        .try_inverse()
        .ok_or_else(|| FitError::Numerical("singular normal matrix for (C, b_x, b_y)".into()))?
        * variance_factor;
    let starts = solve_starts(data, &shared, &weights, &scales, delay);
    let residuals = raw_residuals(data, &shared, &starts, delay);
    if !shared.iter().all(|v| v.is_finite()) || !covariance.iter().all(|v| v.is_finite()) {
        return Err(FitError::Numerical("non-finite pendulum parameters".into()));
    }
    Ok(PendulumFit {
        shared,
        covariance,
        starts,
        weights,
        scales,
        residuals,
        irls_iterations: iterations,
        lm_evaluations: evaluations,
        variance_factor,
        step_rejected: step_mask.iter().map(|m| *m == 0.0).collect(),
    })
}
