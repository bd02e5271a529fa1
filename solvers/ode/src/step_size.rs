//! Step-size heuristics shared by the adaptive methods.

use crate::{Branch, OdeSystem, Options, RhsError, eval_rhs, wrms_norm};

/// Hairer, Norsett & Wanner's starting step (Solving ODEs I, II.4, algorithm
/// "hinit"): from `d0 = ||y0||`, `d1 = ||f(t0, y0)||` and the second
/// difference quotient after an explicit Euler step of `h0 = 0.01 d0/d1`,
/// `h1 = (0.01 / max(d1, d2))^(1/(order+1))`, and the result
/// `min(100 h0, h1)`, capped by `max_step` and the distance to `t_end`.
/// Norms are the weighted RMS norms of [`Options::error_weights`].
///
/// `order` is the order of the method's local error estimate, so the local
/// error scales as `h^(order+1)`: Hairer's `hinit` takes that exponent as
/// its `IORD` (5 for DOPRI5, whose embedded estimate is of order 4, so
/// Dormand-Prince passes `order` = 4; implicit Euler passes 1).
///
/// `f0` is `f(t0, y0)`; `scratch_y` and `scratch_f` are workspaces of length
/// `n`. Returns the step and the number of right-hand side evaluations used.
///
/// # Errors
/// A right-hand side failing at the trial point.
#[allow(clippy::too_many_arguments)]
pub fn initial_step<S: OdeSystem + ?Sized>(
    system: &S,
    options: &Options,
    order: u32,
    t0: f64,
    y0: &[f64],
    f0: &[f64],
    t_end: f64,
    weights: &mut [f64],
    scratch_y: &mut [f64],
    scratch_f: &mut [f64],
) -> Result<(f64, u64), RhsError> {
    let span = (t_end - t0).abs();
    if let Some(h) = options.initial_step {
        return Ok((h.min(options.max_step).min(span), 0));
    }
    options.error_weights(y0, weights);
    let d0 = wrms_norm(y0, weights);
    let d1 = wrms_norm(f0, weights);
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h0 = h0.min(options.max_step).min(span);
    for ((ys, y), f) in scratch_y.iter_mut().zip(y0).zip(f0) {
        *ys = y + h0 * f;
    }
    eval_rhs(system, Branch::Right, t0 + h0, scratch_y, scratch_f)?;
    for (fs, f) in scratch_f.iter_mut().zip(f0) {
        *fs -= f;
    }
    let d2 = wrms_norm(scratch_f, weights) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / f64::from(order + 1))
    };
    let h = (100.0 * h0).min(h1).min(options.max_step).min(span);
    Ok((h.max(options.min_step), 1))
}
