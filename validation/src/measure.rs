//! Error measures and convergence slopes the integrators' tests state their
//! tolerances in.

/// Least-squares slope of `ys` against `xs` (for `log(error)` against
/// `log(h)`: the observed order of convergence). NaN for fewer than two
/// distinct `xs`.
#[must_use]
pub fn slope(xs: &[f64], ys: &[f64]) -> f64 {
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// Largest `|y_i(t)|` of each component over `[0, t_end]` \[s\], sampled at
/// 2001 points: the scale the errors are measured against, so that a
/// component passing through zero at the checked time does not inflate the
/// measure.
#[must_use]
pub fn amplitudes(exact: &dyn Fn(f64) -> Vec<f64>, t_end: f64) -> Vec<f64> {
    let mut a = vec![0.0f64; exact(0.0).len()];
    for k in 0..=2000 {
        let y = exact(t_end * f64::from(k) / 2000.0);
        for (ai, yi) in a.iter_mut().zip(&y) {
            *ai = ai.max(yi.abs());
        }
    }
    a
}

/// `max_i |y_i - exact_i| / amplitude_i`: the error relative to each
/// component's amplitude (from [`amplitudes`]).
#[must_use]
pub fn relative_error(y: &[f64], exact: &[f64], amplitude: &[f64]) -> f64 {
    y.iter()
        .zip(exact)
        .zip(amplitude)
        .map(|((a, b), s)| (a - b).abs() / s)
        .fold(0.0, f64::max)
}
