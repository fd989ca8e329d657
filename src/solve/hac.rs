//! The covariance that holds when consecutive pings share their errors.
//!
//! The used pings, in ping (time) order, have standardised residuals
//! zᵢ = rᵢ/σᵢ and weighted gradients aᵢ = gᵢ/σᵢ (A their n × p matrix,
//! N = AᵀA). When the noise is AR(1) with coefficient φ and variance s²,
//! Cov(z) = s² R(φ), R_ij = φ^|i−j|, and the least-squares estimate has
//!
//! `C = s² N⁻¹ (Aᵀ R A) N⁻¹`, with `E[Σz²] = s² tr((I − H) R)`, H = A N⁻¹ Aᵀ
//!
//! (the generalised least-squares sandwich; e.g. Greene, *Econometric
//! Analysis*, §20.9). Both need φ, and the lag-1 autocorrelation of the
//! residuals is a biased estimate of it: the fit absorbs the slowly varying
//! part of the noise (the gradient rotates slowly along a circle), and the
//! ratio estimator has Kendall's (1954) −2φ/n on top. φ is therefore the
//! value whose *expected* residual autocorrelation under this fit,
//!
//! `E[Σ rᵢrᵢ₊₁]/E[Σ rᵢ²] = tr((I − H) R (I − H) L)/tr((I − H) R) − 2φ/n`
//!
//! (L the lag-1 shift), equals the observed one: an estimating equation
//! solved by regula falsi, every trace in O(n p²) by filtering A with R.
//!
//! Measured on simulated AR(1) range noise (tests/it/honest_stats.rs), the
//! Newey-West estimate on prewhitened scores that this replaced covered the
//! truth 89/87/84% at φ = 0.3/0.6/0.8 (now 92.5/93.8/95.0%): its recolouring 1/(1 − ρ̂)² used the
//! biased ρ̂, and the scores of a least-squares fit sum to zero, which biases
//! any long-run variance taken from them low. That estimate is kept as a
//! guard against correlation that is not AR(1) (the larger one is
//! returned).

use super::model::{Layout, Obs, State};
use crate::stats::serial::{andrews_bandwidth, autocorrelation, bartlett};
use nalgebra::DMatrix;

/// The AR(1) description of the used residuals.
pub(crate) struct Ar1 {
    /// φ: the noise's AR(1) coefficient, bias-corrected.
    pub phi: f64,
    /// tr((I − H) R(φ)): the degrees of freedom of Σz² under AR(1) noise
    /// (n − p for independent noise).
    pub dof: f64,
    /// Σz² over the used pings.
    pub chi2: f64,
    /// Aᵀ R(φ) A.
    m: DMatrix<f64>,
}

/// The weighted gradients aᵢ and standardised residuals zᵢ of the used
/// pings, in ping order: what both the AR(1) fit and the Newey-West guard
/// read, computed once per solve. The rows are one flat array (a vector
/// per ping, and a p × p product per ping and lag, were a tenth of a
/// planning solve's time in the allocator).
pub(crate) struct Rows {
    /// aᵢ, p values per ping, ping after ping.
    a: Vec<f64>,
    /// p: the unknowns.
    p: usize,
    z: Vec<f64>,
}

impl Rows {
    /// The rows at `state`.
    pub(crate) fn new(
        obs: &[Obs],
        sig: &[f64],
        used: &[bool],
        layout: &Layout,
        state: &State,
    ) -> Rows {
        let p = layout.n_params();
        let mut g = vec![0.0; p];
        let n_used = used.iter().filter(|&&u| u).count();
        let (mut a, mut z) = (Vec::with_capacity(n_used * p), Vec::with_capacity(n_used));
        for i in (0..obs.len()).filter(|&i| used[i]) {
            let r = obs[i].residual_and_gradient(state, layout, &mut g);
            a.extend(g.iter().map(|v| v / sig[i]));
            z.push(r / sig[i]);
        }
        Rows { a, p, z }
    }
}

/// Σᵢ wᵢ₊ₗ wᵢᵀ over the rows of `w` (p values each, row after row), summed
/// in row order.
fn lagged_sum(w: &[f64], p: usize, l: usize) -> DMatrix<f64> {
    let mut m = vec![0.0; p * p];
    let rows = || w.chunks_exact(p.max(1));
    for (later, earlier) in rows().skip(l).zip(rows()) {
        for j in 0..p {
            for k in 0..p {
                m[j * p + k] += later[j] * earlier[k];
            }
        }
    }
    DMatrix::from_row_slice(p, p, &m)
}

/// Aᵀ R A, Σ aᵢ bᵢ₊₁ᵀ and Σ bᵢ aᵢ₊₁ᵀ for B = R(φ) A, by a forward and a
/// backward AR(1) filter (bᵢ = fᵢ + hᵢ − aᵢ); `a` holds the rows aᵢ, p each.
fn moments(a: &[f64], p: usize, phi: f64) -> [DMatrix<f64>; 3] {
    // A layout has 2 to 5 unknowns (east, north, up, bias, sound speed): a
    // fixed size lets the compiler unroll the p × p updates.
    match p {
        1 => moments_n::<1>(a, phi),
        2 => moments_n::<2>(a, phi),
        3 => moments_n::<3>(a, phi),
        4 => moments_n::<4>(a, phi),
        5 => moments_n::<5>(a, phi),
        6 => moments_n::<6>(a, phi),
        // No layout has more: the covariance is then unknown, not wrong.
        _ => [(); 3].map(|_| DMatrix::from_element(p, p, f64::NAN)),
    }
}

/// [`moments`] for `P` unknowns: the backward filter into one buffer, then
/// one forward pass that filters fᵢ and accumulates as it goes.
fn moments_n<const P: usize>(a: &[f64], phi: f64) -> [DMatrix<f64>; 3] {
    let rows_a: &[[f64; P]] = as_rows(a);
    let n = rows_a.len();
    // hᵢ = aᵢ + φhᵢ₊₁, then bᵢ = hᵢ + (fᵢ − aᵢ) as the pass reaches i.
    let mut b: Vec<[f64; P]> = rows_a.to_vec();
    for i in (0..n.saturating_sub(1)).rev() {
        let next = b[i + 1];
        for (v, w) in b[i].iter_mut().zip(next) {
            *v += phi * w;
        }
    }
    let mut f = [0.0f64; P];
    let mut m = [[[0.0f64; P]; P]; 3];
    // b[i] is made final one row ahead of its use as bᵢ₊₁.
    let finish = |b: &mut [f64; P], f: &mut [f64; P], a: &[f64; P], first: bool| {
        for k in 0..P {
            f[k] = if first { a[k] } else { a[k] + phi * f[k] };
            b[k] += f[k] - a[k];
        }
    };
    if n > 0 {
        finish(&mut b[0], &mut f, &rows_a[0], true);
    }
    for i in 0..n {
        if i + 1 < n {
            finish(&mut b[i + 1], &mut f, &rows_a[i + 1], false);
        }
        let (ai, bi) = (&rows_a[i], &b[i]);
        for j in 0..P {
            for k in 0..P {
                m[0][j][k] += ai[j] * bi[k];
            }
        }
        if i + 1 < n {
            let (an, bn) = (&rows_a[i + 1], &b[i + 1]);
            for j in 0..P {
                for k in 0..P {
                    m[1][j][k] += ai[j] * bn[k];
                    m[2][j][k] += bi[j] * an[k];
                }
            }
        }
    }
    m.map(|x| DMatrix::from_fn(P, P, |j, k| x[j][k]))
}

/// `a` (rows of `P`) as an array of rows.
fn as_rows<const P: usize>(a: &[f64]) -> &[[f64; P]] {
    let (rows, _) = a.as_chunks::<P>();
    rows
}

/// Fits the AR(1) model to the used residuals; `cov` is N⁻¹. None with
/// fewer than 3 used pings.
pub(crate) fn ar1(rows: &Rows, cov: &DMatrix<f64>) -> Option<Ar1> {
    let (flat, z, p) = (&rows.a, &rows.z, rows.p);
    let n = z.len();
    if n < 3 {
        return None;
    }
    let chi2: f64 = z.iter().map(|v| v * v).sum();
    let observed = (0..n - 1).map(|i| z[i] * z[i + 1]).sum::<f64>() / chi2;
    // Σ aᵢ aᵢ₊₁ᵀ.
    let g = lagged_sum(flat, p, 1).transpose();
    let ng = cov * &g;
    let nf = n as f64;
    let expected = |phi: f64| {
        let [m, k1, k2] = moments(flat, p, phi);
        let hm = cov * &m;
        let dof = nf - hm.trace();
        let lag = (nf - 1.0) * phi - (cov * k1).trace() - (cov * k2).trace() + (&ng * hm).trace();
        (lag / dof - 2.0 * phi / nf, dof, m)
    };
    let phi = solve_phi(
        |phi| {
            let (e, dof, _) = expected(phi);
            (e, dof)
        },
        observed,
        p,
    );
    let (_, dof, m) = expected(phi);
    Some(Ar1 { phi, dof, chi2, m })
}

/// The φ in [−0.95, 0.99] whose expected lag-1 autocorrelation equals
/// `observed`; `f(φ)` gives that expectation and the degrees of freedom
/// tr((I − H)R). Below independence, the root on [−0.95, 0]; above, a
/// scan in steps of 0.025 for the first crossing, then the root in that
/// step. The scan stops where the degrees of freedom fall to p: with a
/// gradient that barely changes over the pings, tr(HR) grows like
/// p(1 + φ)/(1 − φ) and the expectation means nothing beyond, so a search
/// on all of [−0.95, 0.99] could land there.
fn solve_phi(f: impl Fn(f64) -> (f64, f64), observed: f64, p: usize) -> f64 {
    if !observed.is_finite() {
        return 0.0;
    }
    let g = |phi: f64| f(phi).0 - observed;
    let g0 = g(0.0);
    let (lower, upper) = if g0 >= 0.0 {
        let g_lo = g(-0.95);
        if g_lo >= 0.0 {
            return -0.95;
        }
        ((-0.95, g_lo), (0.0, g0))
    } else {
        // The last point scanned, below the observed value.
        let mut last = (0.0f64, g0);
        loop {
            let next = (last.0 + 0.025f64).min(0.99);
            let (e, dof) = f(next);
            if next <= last.0 || dof <= p as f64 {
                return last.0;
            }
            if e - observed >= 0.0 {
                break (last, (next, e - observed));
            }
            last = (next, e - observed);
        }
    };
    bracketed_root(g, lower, upper)
}

/// The root of `g` in [lo, hi], where g(lo) < 0 ≤ g(hi), to 10⁻¹² in φ:
/// regula falsi with the Illinois modification (Dowell & Jarratt 1971),
/// which halves the value kept at an end that two steps in a row leave in
/// place, so that both ends close in (superlinearly, order about 1.44) and
/// a step never leaves the bracket. Bisection took 25 evaluations of the
/// O(n p²) expectation; a whole [`solve_phi`] now takes 3 to 10, scan
/// included (counted on data/deep, data/shallow, the real survey and the
/// 1- and 30-day benchmark missions).
fn bracketed_root(
    g: impl Fn(f64) -> f64,
    (mut lo, mut g_lo): (f64, f64),
    (mut hi, mut g_hi): (f64, f64),
) -> f64 {
    const TOL: f64 = 1e-12;
    // Which end the last step moved: −1 the lower, +1 the upper.
    let mut side = 0;
    for _ in 0..100 {
        if hi - lo <= TOL {
            break;
        }
        let mut m = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        if !(m > lo && m < hi) {
            m = 0.5 * (lo + hi);
        }
        let g_m = g(m);
        if !g_m.is_finite() {
            return 0.5 * (lo + hi);
        }
        if g_m < 0.0 {
            if m - lo <= TOL {
                return m;
            }
            (lo, g_lo) = (m, g_m);
            if side == -1 {
                g_hi *= 0.5;
            }
            side = -1;
        } else {
            if hi - m <= TOL || g_m == 0.0 {
                return m;
            }
            (hi, g_hi) = (m, g_m);
            if side == 1 {
                g_lo *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (lo + hi)
}

/// The covariance under AR(1) noise, (Σz²/tr((I − H)R)) · N⁻¹ AᵀRA N⁻¹, or
/// the Newey-West one when that is larger (correlation that AR(1) does not
/// describe); `cov` is N⁻¹ = (JᵀWJ)⁻¹ over the used pings and `fit` its
/// [`ar1`] fit.
pub(crate) fn hac(rows: &Rows, cov: &DMatrix<f64>, dof: usize, fit: Option<&Ar1>) -> DMatrix<f64> {
    let Some(fit) = fit.filter(|f| f.dof > 0.0) else {
        return cov.clone() * f64::NAN;
    };
    let ar = cov * &fit.m * cov * (fit.chi2 / fit.dof);
    let nw = newey_west(rows, cov, dof, fit.phi);
    let horizontal = |c: &DMatrix<f64>| c[(0, 0)] + c[(1, 1)];
    if horizontal(&nw) > horizontal(&ar) {
        nw
    } else {
        ar
    }
}

/// Newey & West (1987) on the scores sᵢ = aᵢzᵢ, each component prewhitened
/// by the AR(1) coefficient `phi` of the residuals and recoloured by
/// 1/(1 − φ)² (Andrews & Monahan 1992), Bartlett weights at Andrews' (1991)
/// bandwidth of the whitened scores, times n/(n − p).
fn newey_west(rows: &Rows, cov: &DMatrix<f64>, dof: usize, phi: f64) -> DMatrix<f64> {
    let (n, p) = (rows.z.len(), cov.nrows());
    // sᵢ = aᵢzᵢ, then wᵢ = sᵢ − φsᵢ₋₁ for i ≥ 1, flat as the rows.
    let scores: Vec<f64> = rows
        .a
        .chunks_exact(p.max(1))
        .zip(&rows.z)
        .flat_map(|(a, z)| a.iter().map(move |v| v * z))
        .collect();
    let w: Vec<f64> = (p..scores.len())
        .map(|i| scores[i] - scores[i - p] * phi)
        .collect();
    let n_w = n.saturating_sub(1);
    let mean_rho = (0..p)
        .map(|k| {
            let c: Vec<f64> = w.iter().skip(k).step_by(p).copied().collect();
            autocorrelation(&c, 1)
        })
        .filter(|r| r.is_finite())
        .sum::<f64>()
        / p as f64;
    let bw = andrews_bandwidth(mean_rho, n_w);
    let mut meat = lagged_sum(&w, p, 0);
    for l in 1..=bw {
        let gl = lagged_sum(&w, p, l);
        meat += (&gl + gl.transpose()) * bartlett(l, bw);
    }
    // The whitened series has n − 1 terms: scale back to n.
    let recolour = n as f64 / (n - 1) as f64 / (1.0 - phi).powi(2);
    cov * meat * cov * (recolour * n as f64 / dof.max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_root_is_found_to_the_tolerance_in_few_evaluations() {
        // Curved both ways, roots near either end and in the middle.
        for (target, k) in [(0.3f64, 3.0f64), (-0.7, 1.0), (0.999, 5.0), (0.0, 0.5)] {
            let count = std::cell::Cell::new(0);
            let g = |x: f64| {
                count.set(count.get() + 1);
                (k * x).tanh() - target
            };
            let (lo, hi) = (-0.95f64, 0.99f64);
            let want = target.atanh() / k;
            assert!((lo..=hi).contains(&want), "{target}: root {want} outside");
            let root = bracketed_root(g, (lo, g(lo)), (hi, g(hi)));
            assert!((root - want).abs() < 1e-11, "{target}: {root} vs {want}");
            // Measured 5 to 17 inside the bracket, the full [−0.95, 0.99].
            assert!(count.get() <= 2 + 17, "{} evaluations", count.get());
        }
        // A step of the scan: width 0.025, as solve_phi hands it over.
        let count = std::cell::Cell::new(0);
        let g = |x: f64| {
            count.set(count.get() + 1);
            x * x + 0.1 * x - 0.05
        };
        let root = bracketed_root(g, (0.175, g(0.175)), (0.2, g(0.2)));
        let want = (-0.1 + (0.01f64 + 0.2).sqrt()) / 2.0;
        assert!((root - want).abs() < 1e-12, "{root} vs {want}");
        // Measured 6 inside the bracket.
        assert!(count.get() <= 2 + 6, "{} evaluations", count.get());
    }

    #[test]
    fn moments_match_the_explicit_sums() {
        for p in [2usize, 3, 4, 5, 6] {
            // Aᵀ R A, Σ aᵢ bᵢ₊₁ᵀ, Σ bᵢ aᵢ₊₁ᵀ with B = R A, R_ij = φ^|i−j|, summed
            // term by term in O(n²).
            let (n, phi) = (40, 0.7f64);
            let a: Vec<f64> = (0..n * p)
                .map(|k| ((k * 37 % 23) as f64 - 11.0) / 7.0)
                .collect();
            let b: Vec<f64> = (0..n * p)
                .map(|k| {
                    let (i, c) = (k / p, k % p);
                    (0..n)
                        .map(|j| phi.powi((i as i32 - j as i32).abs()) * a[j * p + c])
                        .sum()
                })
                .collect();
            let got = moments(&a, p, phi);
            for (m, (x, y, lag)) in got.iter().zip([(&a, &b, 0), (&a, &b, 1), (&b, &a, 1)]) {
                for j in 0..p {
                    for k in 0..p {
                        let want: f64 = (0..n - lag)
                            .map(|i| x[i * p + j] * y[(i + lag) * p + k])
                            .sum();
                        assert!((m[(j, k)] - want).abs() < 1e-9 * want.abs().max(1.0));
                    }
                }
            }
        }
    }
}
