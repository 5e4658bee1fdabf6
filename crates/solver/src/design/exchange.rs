//! The exchange algorithm behind [`Design::select`] (see the parent module):
//! the greedy start, the DETMAX swaps and the I-criterion refinement on
//! Woodbury updates of M⁻¹ and of every candidate's blocks, with the small
//! dense factorisations they need.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::{Design, Selection, IMPROVEMENT, MAX_PASSES, SCAN_CHUNK};

/// In-place Cholesky of the n × n symmetric matrix `a` (row-major; the
/// lower triangle is read and becomes L); ln det, or `None` unless
/// positive definite.
pub(super) fn cholesky(a: &mut [f64], n: usize) -> Option<f64> {
    let mut log_det = 0.0;
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let l = d.sqrt();
        a[j * n + j] = l;
        log_det += 2.0 * l.ln();
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / l;
        }
    }
    Some(log_det)
}

/// LU with partial pivoting of the n × n matrix `t` (row-major), then
/// solves T·X = B for the n × m `b` in place; returns ln|det T| and the
/// sign of det T, or `None` when T is singular.
pub(super) fn lu_solve(t: &mut [f64], n: usize, b: &mut [f64], m: usize) -> Option<(f64, f64)> {
    let (mut log_det, mut sign) = (0.0, 1.0);
    for k in 0..n {
        let p = (k..n)
            .max_by(|&x, &y| t[x * n + k].abs().total_cmp(&t[y * n + k].abs()))
            .unwrap_or(k);
        let pivot = t[p * n + k];
        if pivot == 0.0 || !pivot.is_finite() {
            return None;
        }
        if p != k {
            for c in 0..n {
                t.swap(k * n + c, p * n + c);
            }
            for c in 0..m {
                b.swap(k * m + c, p * m + c);
            }
            sign = -sign;
        }
        log_det += pivot.abs().ln();
        if pivot < 0.0 {
            sign = -sign;
        }
        for i in k + 1..n {
            let f = t[i * n + k] / pivot;
            if f == 0.0 {
                continue;
            }
            for c in k + 1..n {
                t[i * n + c] -= f * t[k * n + c];
            }
            for c in 0..m {
                b[i * m + c] -= f * b[k * m + c];
            }
        }
    }
    for k in (0..n).rev() {
        for c in 0..m {
            let mut s = b[k * m + c];
            for j in k + 1..n {
                s -= t[k * n + j] * b[j * m + c];
            }
            b[k * m + c] = s / t[k * n + k];
        }
    }
    Some((log_det, sign))
}

/// The exchange's state: a set, the inverse of its information, and every
/// candidate's blocks.
pub(super) struct State<'a> {
    pub(super) d: &'a Design,
    pub(super) chosen: Vec<usize>,
    pub(super) in_set: Vec<bool>,
    pub(super) ridge: f64,
    pub(super) minv: DMatrix<f64>,
    pub(super) log_det: f64,
    /// G_i = A_i M⁻¹ A_iᵀ, candidate i at rows i·r..(i+1)·r (r × r).
    pub(super) g: DMatrix<f64>,
    /// Whether H = M⁻¹M̄M⁻¹, its blocks and trace(M⁻¹M̄) are kept (the I
    /// refinement).
    pub(super) track_h: bool,
    /// H (p × p).
    pub(super) h: DMatrix<f64>,
    /// A_i H A_iᵀ, like `g`.
    pub(super) hb: DMatrix<f64>,
    /// trace(M⁻¹M̄).
    pub(super) trace: f64,
}

impl<'a> State<'a> {
    pub(super) fn new(d: &'a Design, chosen: Vec<usize>, ridge: f64) -> Option<State<'a>> {
        let n = d.a.nrows() / d.r;
        let mut in_set = vec![false; n];
        for &i in &chosen {
            in_set[i] = true;
        }
        let mut s = State {
            d,
            chosen,
            in_set,
            ridge,
            minv: DMatrix::zeros(0, 0),
            log_det: 0.0,
            g: DMatrix::zeros(0, 0),
            track_h: false,
            h: DMatrix::zeros(0, 0),
            hb: DMatrix::zeros(0, 0),
            trace: 0.0,
        };
        s.refresh()?;
        Some(s)
    }

    /// The stacked rows of `set`.
    pub(super) fn rows(&self, set: &[usize]) -> DMatrix<f64> {
        stack(&self.d.a, self.d.r, set)
    }

    /// M⁻¹, ln det and the blocks from scratch (no drift from the updates).
    pub(super) fn refresh(&mut self) -> Option<()> {
        let p = self.d.a.ncols();
        let s = self.rows(&self.chosen);
        let mut m = s.tr_mul(&s);
        for j in 0..p {
            m[(j, j)] += self.ridge + self.d.prior[j];
        }
        let chol = m.cholesky()?;
        self.log_det = 2.0
            * chol
                .l_dirty()
                .diagonal()
                .iter()
                .map(|v| v.ln())
                .sum::<f64>();
        self.minv = chol.inverse();
        self.g = blocks(&self.d.a, self.d.r, &(&self.d.a * &self.minv));
        if self.track_h {
            self.h = &self.minv * &self.d.mean_validation * &self.minv;
            self.hb = blocks(&self.d.a, self.d.r, &(&self.d.a * &self.h));
            self.trace = (&self.minv * &self.d.mean_validation).trace();
        }
        Some(())
    }

    /// Applies M += Σ sign_k · A_kᵀA_k for the candidates of `change`.
    pub(super) fn update(&mut self, change: &[(usize, f64)]) -> Option<()> {
        let r = self.d.r;
        let q = r * change.len();
        let mut u = DMatrix::zeros(self.d.a.ncols(), q);
        let mut c = vec![0.0; q];
        for (k, &(i, sign)) in change.iter().enumerate() {
            u.columns_mut(k * r, r)
                .copy_from(&self.d.a.rows(i * r, r).transpose());
            c[k * r..(k + 1) * r].fill(sign);
        }
        let mu = &self.minv * &u; // p × q
        let mut t = u.tr_mul(&mu);
        for k in 0..q {
            t[(k, k)] += c[k];
        }
        // One LU of T gives det T (the change of det M) and T⁻¹.
        let lu = t.lu();
        let det_t = lu.determinant();
        let sign_c: f64 = c.iter().product();
        if !det_t.is_finite() || det_t * sign_c <= 0.0 {
            return None;
        }
        let log_det_t = det_t.abs().ln();
        let t_inv = lu.try_inverse()?;
        // With W = M⁻¹U: H' = (M⁻¹ − W T⁻¹ Wᵀ) M̄ (M⁻¹ − W T⁻¹ Wᵀ), so
        // A_i H' A_iᵀ = A_i H A_iᵀ − Y_i T⁻¹ Z_iᵀ − Z_i T⁻¹ Y_iᵀ
        //              + Y_i T⁻¹ (WᵀM̄W) T⁻¹ Y_iᵀ, Y = A·W, Z = A·M⁻¹M̄W.
        let h_terms = self.track_h.then(|| {
            let mbar_w = &self.d.mean_validation * &mu;
            (&self.d.a * (&self.minv * &mbar_w), mu.tr_mul(&mbar_w))
        });
        self.minv -= &mu * &t_inv * mu.transpose();
        self.log_det += log_det_t;
        let y = &self.d.a * &mu; // N·r × q
        let yt = &y * &t_inv;
        let n = self.in_set.len();
        for i in 0..n {
            let yi = y.rows(i * r, r);
            let yti = yt.rows(i * r, r);
            let delta = yti * yi.transpose();
            let mut gi = self.g.rows_mut(i * r, r);
            gi -= delta;
            if let Some((z, wmw)) = &h_terms {
                let zi = z.rows(i * r, r);
                let delta =
                    yti * zi.transpose() + zi * yti.transpose() - yti * wmw * yti.transpose();
                let mut hi = self.hb.rows_mut(i * r, r);
                hi -= delta;
            }
        }
        if self.track_h {
            self.h = &self.minv * &self.d.mean_validation * &self.minv;
            self.trace = (&self.minv * &self.d.mean_validation).trace();
        }
        for &(i, sign) in change {
            self.in_set[i] = sign > 0.0;
        }
        Some(())
    }
}

/// Rows `set` of `a` (r rows each), stacked.
pub(super) fn stack(a: &DMatrix<f64>, r: usize, set: &[usize]) -> DMatrix<f64> {
    let mut s = DMatrix::zeros(set.len() * r, a.ncols());
    for (k, &i) in set.iter().enumerate() {
        s.rows_mut(k * r, r).copy_from(&a.rows(i * r, r));
    }
    s
}

/// The r × r blocks A_i·Bᵀ_i of every candidate, B = A·X (N·r × p).
pub(super) fn blocks(a: &DMatrix<f64>, r: usize, b: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows() / r;
    let mut g = DMatrix::zeros(n * r, r);
    for i in 0..n {
        let block = b.rows(i * r, r) * a.rows(i * r, r).transpose();
        g.rows_mut(i * r, r).copy_from(&block);
    }
    g
}

/// Block i (r × r) of `m`, row-major, into `out`.
pub(super) fn block_into(m: &DMatrix<f64>, r: usize, i: usize, out: &mut [f64]) {
    for a in 0..r {
        for b in 0..r {
            out[a * r + b] = m[(i * r + a, b)];
        }
    }
}

/// The change of a swap of candidate `i` in for `o` out: Δ ln det, and
/// Δ trace(M⁻¹M̄) when `h` (H-blocks of i, of i with o, and of o) is given.
/// `gi`, `x` (A_i M⁻¹ A_oᵀ) and `goo` are r × r, row-major.
pub(super) struct SwapScratch {
    pub(super) t: Vec<f64>,
    pub(super) v: Vec<f64>,
}

impl SwapScratch {
    pub(super) fn new(r: usize) -> SwapScratch {
        SwapScratch {
            t: vec![0.0; 4 * r * r],
            v: vec![0.0; 4 * r * r],
        }
    }

    /// T = [[I + G_i, X], [Xᵀ, G_oo − I]]; returns Δ ln det and, with the
    /// H blocks, Δ trace(M⁻¹M̄) = −trace(T⁻¹V).
    pub(super) fn evaluate(
        &mut self,
        r: usize,
        gi: &[f64],
        x: &[f64],
        goo: &[f64],
        h: Option<(&[f64], &[f64], &[f64])>,
    ) -> Option<(f64, f64)> {
        let n = 2 * r;
        for a in 0..r {
            for b in 0..r {
                let id = if a == b { 1.0 } else { 0.0 };
                self.t[a * n + b] = id + gi[a * r + b];
                self.t[a * n + r + b] = x[a * r + b];
                self.t[(r + a) * n + b] = x[b * r + a];
                self.t[(r + a) * n + r + b] = goo[a * r + b] - id;
            }
        }
        let m = if let Some((hi, hx, hoo)) = h {
            for a in 0..r {
                for b in 0..r {
                    self.v[a * n + b] = hi[a * r + b];
                    self.v[a * n + r + b] = hx[a * r + b];
                    self.v[(r + a) * n + b] = hx[b * r + a];
                    self.v[(r + a) * n + r + b] = hoo[a * r + b];
                }
            }
            n
        } else {
            0
        };
        let (log_det, sign) = lu_solve(&mut self.t, n, &mut self.v[..n * m], m)?;
        // det C = (−1)^r: the swap keeps M positive definite iff
        // sign(det T)·(−1)^r > 0.
        let sign_c = if r.is_multiple_of(2) { 1.0 } else { -1.0 };
        if sign * sign_c <= 0.0 {
            return None;
        }
        let trace = if m > 0 {
            -(0..n).map(|k| self.v[k * n + k]).sum::<f64>()
        } else {
            0.0
        };
        Some((log_det, trace))
    }
}

impl Design {
    pub(super) fn selection(&self, refine: bool) -> Selection {
        let start = self.greedy();
        let greedy_log_det = self.evaluate(&start).log_det;
        // Exchange on the exact information once it is invertible; the
        // ridge stays only while the greedy set is singular.
        let ridge = if greedy_log_det.is_finite() {
            0.0
        } else {
            self.ridge()
        };
        let mut sel = Selection {
            chosen: start.clone(),
            greedy_log_det,
            d_swaps: 0,
            i_swaps: 0,
            passes: 0,
        };
        let Some(mut s) = State::new(self, start, ridge) else {
            return sel;
        };
        let r = self.r;
        let mut goo = vec![0.0; r * r];
        for _ in 0..MAX_PASSES {
            sel.passes += 1;
            let mut improved = false;
            for slot in 0..s.chosen.len() {
                let o = s.chosen[slot];
                let w = &s.minv * s.d.a.rows(o * r, r).transpose(); // p × r
                let xs = &self.a * &w; // N·r × r
                block_into(&xs, r, o, &mut goo);
                let best = self.best_swap(&s, &xs, &goo, None, |dl, _| {
                    (dl > IMPROVEMENT).then_some(dl)
                });
                if let Some((i, _)) = best {
                    if s.update(&[(i, 1.0), (o, -1.0)]).is_some() {
                        s.chosen[slot] = i;
                        sel.d_swaps += 1;
                        improved = true;
                    } else if s.refresh().is_none() {
                        break;
                    }
                }
            }
            if s.refresh().is_none() || !improved {
                break;
            }
            if s.ridge > 0.0 && self.evaluate(&s.chosen).log_det.is_finite() {
                s.ridge = 0.0;
                if s.refresh().is_none() {
                    break;
                }
            }
        }
        if refine && s.ridge == 0.0 {
            self.refine(&mut s, greedy_log_det, &mut sel);
        }
        sel.chosen = s.chosen;
        sel
    }

    /// The candidate (outside the set) whose swap for the chosen pose with
    /// blocks `xs` (A·M⁻¹A_oᵀ) and `goo` scores highest by `score` (of
    /// Δ ln det and Δ trace(M⁻¹M̄); `None`: not acceptable). The candidates
    /// are scanned in parallel chunks; ties go to the lowest index, so the
    /// choice does not depend on the number of threads.
    pub(super) fn best_swap(
        &self,
        s: &State<'_>,
        xs: &DMatrix<f64>,
        goo: &[f64],
        h: Option<(&DMatrix<f64>, &DMatrix<f64>, &[f64])>,
        score: impl Fn(f64, f64) -> Option<f64> + Sync,
    ) -> Option<(usize, f64)> {
        let r = self.r;
        let n = self.candidates();
        let scan = |range: std::ops::Range<usize>| {
            let mut scratch = SwapScratch::new(r);
            let mut b = vec![vec![0.0; r * r]; 4];
            let mut best: Option<(usize, f64)> = None;
            for i in range {
                if s.in_set[i] {
                    continue;
                }
                let [gi, x, hi, hxi] = &mut b[..] else {
                    return None;
                };
                block_into(&s.g, r, i, gi);
                block_into(xs, r, i, x);
                let hs = h.map(|(hb, hx, hoo)| {
                    block_into(hb, r, i, hi);
                    block_into(hx, r, i, hxi);
                    (&hi[..], &hxi[..], hoo)
                });
                let Some((dl, dt)) = scratch.evaluate(r, gi, x, goo, hs) else {
                    continue;
                };
                if let Some(v) = score(dl, dt) {
                    if best.is_none_or(|(_, b)| v > b) {
                        best = Some((i, v));
                    }
                }
            }
            best
        };
        let better = |a: Option<(usize, f64)>, b: Option<(usize, f64)>| match (a, b) {
            (Some(x), Some(y)) => Some(if y.1 > x.1 || (y.1 == x.1 && y.0 < x.0) {
                y
            } else {
                x
            }),
            (x, None) => x,
            (None, y) => y,
        };
        if n <= SCAN_CHUNK {
            return scan(0..n);
        }
        (0..n.div_ceil(SCAN_CHUNK))
            .into_par_iter()
            .map(|c| scan(c * SCAN_CHUNK..((c + 1) * SCAN_CHUNK).min(n)))
            .reduce(|| None, better)
    }

    /// Swaps that lower trace(M⁻¹M̄) while ln det stays at or above `floor`;
    /// each swap updates M⁻¹ and the G and H blocks by Woodbury's identity,
    /// and is undone if, updated, it does not keep its promise.
    pub(super) fn refine(&self, s: &mut State<'_>, floor: f64, sel: &mut Selection) {
        let r = self.r;
        s.track_h = true;
        if s.refresh().is_none() {
            return;
        }
        let (mut goo, mut hoo) = (vec![0.0; r * r], vec![0.0; r * r]);
        for _ in 0..MAX_PASSES {
            sel.passes += 1;
            let mut improved = false;
            for slot in 0..s.chosen.len() {
                let o = s.chosen[slot];
                let ao = self.a.rows(o * r, r).transpose();
                let xs = &self.a * (&s.minv * &ao);
                let hx = &self.a * (&s.h * &ao);
                block_into(&xs, r, o, &mut goo);
                block_into(&hx, r, o, &mut hoo);
                let (log_det, current) = (s.log_det, s.trace);
                let best = self.best_swap(s, &xs, &goo, Some((&s.hb, &hx, &hoo)), |dl, dt| {
                    (log_det + dl >= floor && dt < -IMPROVEMENT * current).then_some(-dt)
                });
                let Some((i, _)) = best else { continue };
                let kept = s.update(&[(i, 1.0), (o, -1.0)]).is_some()
                    && s.log_det >= floor
                    && s.trace < current;
                if kept {
                    s.chosen[slot] = i;
                    sel.i_swaps += 1;
                    improved = true;
                } else {
                    s.in_set[i] = false;
                    s.in_set[o] = true;
                    if s.refresh().is_none() {
                        return;
                    }
                }
            }
            // Each pass ends from scratch: no drift from the updates.
            if s.refresh().is_none() || !improved {
                break;
            }
        }
    }
}
