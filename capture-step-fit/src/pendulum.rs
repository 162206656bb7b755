//! The pendulum fit: one shared C (or one per axis) and CoM offset b, a free start
//! state per step.
//!
//! Model of step k (λ_k, rows i, τ_i = t_i − t_ref,k), per axis a ∈ {x, y}:
//!
//! ```text
//! position:  p_i = b_a + p0 cosh(C_a τ_i) + (v0/C_a) sinh(C_a τ_i)             (Eq. 14)
//! velocity:  v_i =       p0 C_a sinh(C_a τ'_i) + v0 cosh(C_a τ'_i),  τ' = τ − d   (Eq. 15)
//! ```
//!
//! with d the velocity column's delay (0 unless configured) and C_x = C_y = C, the
//! paper's one pendulum, unless [`FitOptions::per_axis_pendulum`] asks for one C per
//! axis. The fitted vector θ ([`Params`], [`Layout`]) is (ln C, b_x, b_y) or, per axis,
//! (ln C_x, b_x, ln C_y, b_y); per axis the two axes decouple (each axis's residuals
//! depend only on its own ln C_a, b_a and start states), so the normal matrix is block
//! diagonal and each C gets its own uncertainty. For fixed θ the model is linear in
//! every step's (p0, v0): those are solved in closed form (2 × 2 normal equations per
//! step and axis, `nalgebra`), and Levenberg–Marquardt (`levenberg-marquardt` crate,
//! one implementation for both dimensions of θ) minimises the projected residual over
//! θ — variable projection with Kaufman's Jacobian. Residuals are standardised by a
//! per-channel noise scale and weighted by iteratively reweighted least squares: two
//! passes of Huber weights (k = 1.345), then Tukey's bisquare (c = 4.685), which gives
//! the spikes after a support exchange (Fig. 5) weight zero. The start is the best of a
//! log-spaced grid over `c_range` — for the one C, or for each axis's C scored by that
//! axis's channels (with its offset profiled out) — scored by the robust profile
//! likelihood Σ n_ch·ln s_ch (s_ch the MAD scale of channel ch's residuals), and the
//! solver keeps every C inside `c_range`.

use crate::FitOptions;
use crate::error::FitError;
use crate::log::Log;
use crate::segment::Step;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::allocator::Allocator;
use nalgebra::{
    DMatrix, DefaultAllocator, DimName, Dyn, Matrix2, OMatrix, OVector, Owned, U3, U4, Vector2,
};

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

/// How the fitted parameter vector θ maps onto the pendulum of each axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// θ = (ln C, b_x, b_y): one C for both axes (the paper's).
    Shared,
    /// θ = (ln C_x, b_x, ln C_y, b_y): one C per axis; the axes decouple.
    PerAxis,
}

impl Layout {
    /// The layout [`FitOptions::per_axis_pendulum`] asks for.
    pub fn of(options: &FitOptions) -> Self {
        if options.per_axis_pendulum {
            Layout::PerAxis
        } else {
            Layout::Shared
        }
    }

    /// The number of parameters in θ.
    pub fn parameters(self) -> usize {
        match self {
            Layout::Shared => 3,
            Layout::PerAxis => 4,
        }
    }

    /// The index of ln C of `axis` (0 sagittal, 1 lateral) in θ.
    pub fn ln_c(self, axis: usize) -> usize {
        match self {
            Layout::Shared => 0,
            Layout::PerAxis => 2 * axis,
        }
    }

    /// The index of the CoM offset b of `axis` in θ.
    pub fn b(self, axis: usize) -> usize {
        match self {
            Layout::Shared => 1 + axis,
            Layout::PerAxis => 2 * axis + 1,
        }
    }

    /// The axes that share one C (each group gets its own grid start).
    fn groups(self) -> &'static [&'static [usize]] {
        match self {
            Layout::Shared => &[&[0, 1]],
            Layout::PerAxis => &[&[0], &[1]],
        }
    }

    /// θ's names, for error messages.
    fn names(self) -> &'static str {
        match self {
            Layout::Shared => "(C, b_x, b_y)",
            Layout::PerAxis => "(C_x, b_x, C_y, b_y)",
        }
    }
}

/// The fitted pendulum parameters θ (see [`Layout`]): ln C and b per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// How `theta` maps onto the axes.
    pub layout: Layout,
    /// θ; entries from `layout.parameters()` on are unused (0).
    pub theta: [f64; 4],
}

impl Params {
    /// All of θ at `ln_c` for the logarithms of C and 0 for the offsets.
    fn start(layout: Layout, ln_c: [f64; 2]) -> Self {
        let mut theta = [0.0; 4];
        for (axis, lc) in ln_c.into_iter().enumerate() {
            theta[layout.ln_c(axis)] = lc;
        }
        Params { layout, theta }
    }

    /// θ's used entries.
    pub fn values(&self) -> &[f64] {
        &self.theta[..self.layout.parameters()]
    }

    /// ln C of `axis`.
    pub fn ln_c(&self, axis: usize) -> f64 {
        self.theta[self.layout.ln_c(axis)]
    }

    /// C of `axis`, 1/s.
    pub fn c(&self, axis: usize) -> f64 {
        libm::exp(self.ln_c(axis))
    }

    /// (C_x, C_y), 1/s.
    pub fn pendulum_constants(&self) -> [f64; 2] {
        [self.c(0), self.c(1)]
    }

    /// The CoM offset b of `axis`, m.
    pub fn b(&self, axis: usize) -> f64 {
        self.theta[self.layout.b(axis)]
    }
}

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

/// Solves one step's (p0, v0) on `axis` for that axis's pendulum (C = `c`, offset
/// `b`) and weights `w`.
#[allow(clippy::needless_range_loop)] // indexes parallel arrays (τ, observations, weights)
fn solve_axis(
    d: &StepData,
    w: &[Vec<f64>; 4],
    axis: usize,
    (c, b): (f64, f64),
    scales: &[f64; 4],
    delay: f64,
) -> AxisStart {
    let (pc, vc) = (2 * axis, 2 * axis + 1);
    let (sp2, sv2) = (scales[pc] * scales[pc], scales[vc] * scales[vc]);
    let mut normal = Matrix2::zeros();
    let mut rhs = Vector2::zeros();
    for i in 0..d.len() {
        let (chp, shp) = cosh_sinh(c * d.tau[i]);
        let row_p = Vector2::new(chp, shp / c);
        let wp = w[pc][i] / sp2;
        normal += wp * row_p * row_p.transpose();
        rhs += wp * (d.obs[pc][i] - b) * row_p;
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
}

/// Solves every step's (p0, v0) per axis for fixed pendulum parameters and weights.
pub(crate) fn solve_starts(
    data: &[StepData],
    params: &Params,
    weights: &[[Vec<f64>; 4]],
    scales: &[f64; 4],
    delay: f64,
) -> Vec<[AxisStart; 2]> {
    data.iter()
        .zip(weights)
        .map(|(d, w)| {
            std::array::from_fn(|axis| {
                let pendulum = (params.c(axis), params.b(axis));
                solve_axis(d, w, axis, pendulum, scales, delay)
            })
        })
        .collect()
}

/// Raw residuals (observation − model), per step and channel, in the log's units.
pub(crate) fn raw_residuals(
    data: &[StepData],
    params: &Params,
    starts: &[[AxisStart; 2]],
    delay: f64,
) -> Vec<[Vec<f64>; 4]> {
    let c = params.pendulum_constants();
    data.iter()
        .zip(starts)
        .map(|(d, st)| {
            let mut r: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(d.len()));
            for i in 0..d.len() {
                for axis in 0..2 {
                    let p = lipm(c[axis], st[axis], d.tau[i])[0] + params.b(axis);
                    let v = lipm(c[axis], st[axis], d.tau[i] - delay)[1];
                    r[2 * axis].push(d.obs[2 * axis][i] - p);
                    r[2 * axis + 1].push(d.obs[2 * axis + 1][i] - v);
                }
            }
            r
        })
        .collect()
}

/// The robust (MAD) noise scale of every channel's residuals.
fn channel_scales(res: &[[Vec<f64>; 4]]) -> [f64; 4] {
    std::array::from_fn(|ch| {
        (MAD_TO_STD * median_abs(res.iter().flat_map(|r| r[ch].iter().copied())))
            .max(SCALE_FLOOR[ch])
    })
}

type Residuals = OVector<f64, Dyn>;

/// The variable-projection least-squares problem over θ ([`Params`]).
struct Projected<'a> {
    data: &'a [StepData],
    weights: &'a [[Vec<f64>; 4]],
    /// 1 for the steps in the objective, 0 for the steps rejected as a whole.
    step_mask: &'a [f64],
    scales: [f64; 4],
    delay: f64,
    params: Params,
    rows: usize,
    /// The search range of ln C (`FitOptions::c_range`): outside it the residuals are
    /// not evaluated, so the solver cannot leave it.
    ln_c_range: [f64; 2],
}

impl Projected<'_> {
    /// Whether θ is finite and every ln C lies in its search range.
    fn admissible(&self) -> bool {
        let range = self.ln_c_range[0]..=self.ln_c_range[1];
        self.params.values().iter().all(|v| v.is_finite())
            && (0..2).all(|axis| range.contains(&self.params.ln_c(axis)))
    }

    /// Standardised weighted residuals and, if asked, Kaufman's Jacobian (rows × θ).
    #[allow(clippy::needless_range_loop)] // indexes parallel arrays (τ, observations, weights)
    fn evaluate(&self, with_jacobian: bool) -> (Residuals, Option<DMatrix<f64>>) {
        let layout = self.params.layout;
        let starts = solve_starts(
            self.data,
            &self.params,
            self.weights,
            &self.scales,
            self.delay,
        );
        let mut r = OVector::<f64, Dyn>::zeros(self.rows);
        let mut jac = with_jacobian.then(|| DMatrix::<f64>::zeros(self.rows, layout.parameters()));
        let mut offset = 0;
        // Scratch per step and axis: basis columns a1, a2 and derivative columns g (θ).
        let mut a1 = Vec::new();
        let mut a2 = Vec::new();
        let mut g: Vec<Vec<f64>> = vec![Vec::new(); layout.parameters()];
        for (k, ((d, w), st)) in self.data.iter().zip(self.weights).zip(&starts).enumerate() {
            let n = d.len();
            let mask = self.step_mask[k];
            for axis in 0..2 {
                let (pc, vc) = (2 * axis, 2 * axis + 1);
                let [p0, v0] = st[axis];
                let (c, b) = (self.params.c(axis), self.params.b(axis));
                let (ln_c_column, b_column) = (layout.ln_c(axis), layout.b(axis));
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
                                p0 * chv + v0 / c * shv + b,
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
                            let db = if ch == pc { -sw } else { 0.0 };
                            for (j, col) in g.iter_mut().enumerate() {
                                col.push(if j == ln_c_column {
                                    -sw * dmodel_dc * c
                                } else if j == b_column {
                                    db
                                } else {
                                    0.0
                                });
                            }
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

/// θ as a vector of `N` = `layout.parameters()` entries: one implementation for both layouts
/// (U3 shared, U4 per axis).
impl<N: DimName> LeastSquaresProblem<f64, Dyn, N> for Projected<'_>
where
    DefaultAllocator: Allocator<N> + Allocator<Dyn, N>,
{
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, N>;
    type ParameterStorage = Owned<f64, N>;

    fn set_params(&mut self, x: &OVector<f64, N>) {
        self.params.theta[..N::dim()].copy_from_slice(x.as_slice());
    }

    fn params(&self) -> OVector<f64, N> {
        OVector::<f64, N>::from_column_slice(&self.params.theta[..N::dim()])
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        if !self.admissible() {
            return None;
        }
        let (r, _) = self.evaluate(false);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, N>> {
        if !self.admissible() {
            return None;
        }
        let (_, j) = self.evaluate(true);
        j.filter(|j| j.iter().all(|v| v.is_finite()))
            .map(|j| OMatrix::<f64, Dyn, N>::from_column_slice(j.as_slice()))
    }
}

/// Levenberg–Marquardt on `problem`, θ of its layout's dimension.
fn minimize(problem: Projected<'_>) -> (Projected<'_>, usize) {
    let lm = LevenbergMarquardt::new();
    let (problem, report) = match problem.params.layout {
        Layout::Shared => lm.minimize::<U3, Dyn, _>(problem),
        Layout::PerAxis => lm.minimize::<U4, Dyn, _>(problem),
    };
    (problem, report.number_of_evaluations)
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
    pub params: Params,
    /// Covariance of θ ([`Params::values`]).
    pub covariance: DMatrix<f64>,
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

/// `params` with every axis's CoM offset b_a replaced by the one that minimises the
/// weighted squared standardised residuals at its C (the start states solved anew):
/// the residuals are affine in b_a, so their values at b = 0 and b = 1 give the line
/// and its minimum.
fn profile_offsets(
    data: &[StepData],
    params: Params,
    weights: &[[Vec<f64>; 4]],
    scales: &[f64; 4],
    delay: f64,
) -> Params {
    let layout = params.layout;
    let residuals_at = |b: f64| {
        let mut p = params;
        for axis in 0..2 {
            p.theta[layout.b(axis)] = b;
        }
        let starts = solve_starts(data, &p, weights, scales, delay);
        raw_residuals(data, &p, &starts, delay)
    };
    let (r0, r1) = (residuals_at(0.0), residuals_at(1.0));
    let mut profiled = params;
    for axis in 0..2 {
        let (mut num, mut den) = (0.0, 0.0);
        for ((a, b), w) in r0.iter().zip(&r1).zip(weights) {
            for ch in [2 * axis, 2 * axis + 1] {
                let s2 = scales[ch] * scales[ch];
                for ((x0, x1), wi) in a[ch].iter().zip(&b[ch]).zip(&w[ch]) {
                    let u = x1 - x0;
                    num += wi * x0 * u / s2;
                    den += wi * u * u / s2;
                }
            }
        }
        if den > 0.0 && (num / den).is_finite() {
            profiled.theta[layout.b(axis)] = -num / den;
        }
    }
    profiled
}

/// The starting θ: for every group of axes that shares one C ([`Layout`]), the best C
/// of a log-spaced grid over `ln_c_range`, and the robust noise scales of that group's
/// channels at it. Per axis, every grid point's CoM offsets are profiled out
/// ([`profile_offsets`]): scored at b = 0, the sagittal axis prefers a C so low that
/// p0 can stand in for the offset (on the steps in place, where the sagittal CoM
/// stands still), and Levenberg–Marquardt started there can stall at the bound of
/// `c_range`; in the shared fit the lateral swing dominates the score and b = 0 is kept
/// (the paper's fit, unchanged). Each C is scored by the robust profile likelihood Σ_ch n_ch·ln s_ch
/// over the group's channels, with s_ch the MAD scale of channel ch's residuals at
/// that C: it compares fits whose misfit is far above the sensor noise (a robot whose
/// CoM is not quite a pendulum) without the bounded loss saturating, which made every
/// C look alike and sent the search to a bound of `c_range`.
fn grid_start(
    data: &[StepData],
    layout: Layout,
    weights: &[[Vec<f64>; 4]],
    scales: [f64; 4],
    delay: f64,
    [lo, hi]: [f64; 2],
) -> (Params, [f64; 4]) {
    let grid = 40;
    let groups = layout.groups();
    // Per group: (score, θ, the channel scales there).
    let fallback = Params::start(layout, [libm::log(2.0); 2]);
    let mut best = vec![(f64::INFINITY, fallback, scales); groups.len()];
    for k in 0..=grid {
        let lc = lo + (hi - lo) * k as f64 / grid as f64;
        // The axes are independent for a fixed C: one evaluation scores every group.
        let mut params = Params::start(layout, [lc, lc]);
        if layout == Layout::PerAxis {
            params = profile_offsets(data, params, weights, &scales, delay);
        }
        let starts = solve_starts(data, &params, weights, &scales, delay);
        let res = raw_residuals(data, &params, &starts, delay);
        let robust = channel_scales(&res);
        for (group, best) in groups.iter().zip(best.iter_mut()) {
            let score: f64 = group
                .iter()
                .flat_map(|&axis| [2 * axis, 2 * axis + 1])
                .map(|ch| {
                    let n: usize = res.iter().map(|r| r[ch].len()).sum();
                    n as f64 * libm::log(robust[ch])
                })
                .sum();
            if score < best.0 {
                *best = (score, params, robust);
            }
        }
    }
    let mut start = fallback;
    let mut start_scales = scales;
    for (group, (_, params, robust)) in groups.iter().zip(&best) {
        for &axis in *group {
            start.theta[layout.ln_c(axis)] = params.ln_c(axis);
            start.theta[layout.b(axis)] = params.b(axis);
            for ch in [2 * axis, 2 * axis + 1] {
                start_scales[ch] = robust[ch];
            }
        }
    }
    (start, start_scales)
}

/// Fits the pendulum parameters θ ([`Layout::of`] `options`) and every step's start
/// state.
pub(crate) fn fit(data: &[StepData], options: &FitOptions) -> Result<PendulumFit, FitError> {
    let delay = options.velocity_delay;
    let layout = Layout::of(options);
    let rows: usize = data.iter().map(|d| 4 * d.len()).sum();
    let mut weights: Vec<[Vec<f64>; 4]> = data
        .iter()
        .map(|d| std::array::from_fn(|_| vec![1.0; d.len()]))
        .collect();
    let (lo, hi) = (libm::log(options.c_range[0]), libm::log(options.c_range[1]));
    let (mut params, mut scales) = grid_start(
        data,
        layout,
        &weights,
        difference_scales(data),
        delay,
        [lo, hi],
    );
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
            params,
            rows,
            ln_c_range: [lo, hi],
        };
        let (problem, used) = minimize(problem);
        evaluations += used;
        let previous = params;
        // A solver that stopped on a trial point it could not evaluate (outside the
        // range of C, or not finite) leaves that point in the problem: keep the last one.
        if problem.admissible() {
            params = problem.params;
        }
        let starts = solve_starts(data, &params, &weights, &scales, delay);
        let res = raw_residuals(data, &params, &starts, delay);
        scales = channel_scales(&res);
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
            step_mask = reject_steps(data, &weights, &res, &scales);
        }
        // Converged: ln C moved by less than 1e-7 (relative) and b by less than 1e-7 m,
        // and the same steps are in.
        let change = params
            .values()
            .iter()
            .zip(previous.values())
            .map(|(now, before)| (now - before).abs())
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
        params,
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
    let parameters = layout.parameters() + 4 * step_mask.iter().filter(|m| **m > 0.0).count();
    if n_eff <= parameters {
        return Err(FitError::Numerical(format!(
            "{n_eff} samples with weight for {parameters} parameters"
        )));
    }
    let variance_factor = r.norm_squared() / (n_eff - parameters) as f64;
    let jtj = jac.transpose() * &jac;
    let covariance = jtj.try_inverse().ok_or_else(|| {
        FitError::Numerical(format!("singular normal matrix for {}", layout.names()))
    })? * variance_factor;
    let starts = solve_starts(data, &params, &weights, &scales, delay);
    let residuals = raw_residuals(data, &params, &starts, delay);
    if !params.values().iter().all(|v| v.is_finite()) || !covariance.iter().all(|v| v.is_finite()) {
        return Err(FitError::Numerical("non-finite pendulum parameters".into()));
    }
    Ok(PendulumFit {
        params,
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

/// The step mask (1 in, 0 out) of the rejection of whole steps: a step whose mean
/// squared standardised residual over its rows with weight > 0, worst channel, lies
/// more than 5 standard deviations of a χ² mean above the median step's is out —
/// unless half the steps or more would be.
fn reject_steps(
    data: &[StepData],
    weights: &[[Vec<f64>; 4]],
    res: &[[Vec<f64>; 4]],
    scales: &[f64; 4],
) -> Vec<f64> {
    let stats: Vec<f64> = weights
        .iter()
        .zip(res)
        .map(|(w, r)| {
            (0..4)
                .map(|ch| {
                    let (sum, n) = w[ch].iter().zip(&r[ch]).fold((0.0, 0.0), |a, (wi, ri)| {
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
    if 2 * rejected < mask.len() {
        mask
    } else {
        vec![1.0; data.len()]
    }
}
