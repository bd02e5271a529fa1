//! The Bessel function of the first kind of order one, `J_1(x)`, for the
//! Hertzian contact filter `2 J_1(k a) / (k a)`.

use std::f64::consts::PI;

/// `J_1(x)` for real `x`.
///
/// From Bessel's integral `J_1(x) = (1/pi) int_0^pi cos(tau - x sin tau) dtau`,
/// whose integrand is smooth and periodic: the trapezoidal rule with `m`
/// points over the full period is exact up to aliased terms of the size of
/// `J_{m-1}(x)`, negligible once `m > |x| + 16 (|x|/2)^(1/3) + 40`
/// (round-off, about 1e-16 absolute). Beyond `|x| = 2000` the cost would grow; there the Hankel
/// asymptotic expansion (five terms, relative error below 1e-15 at that
/// size) is used. `J_1` is odd: `J_1(-x) = -J_1(x)`. Non-finite input gives NaN.
#[must_use]
pub fn bessel_j1(x: f64) -> f64 {
    if !x.is_finite() {
        return f64::NAN;
    }
    let ax = x.abs();
    let value = if ax > 2000.0 {
        asymptotic(ax)
    } else {
        // Points over [0, 2 pi): by symmetry of the integrand (even about
        // tau = pi for order one) the sum over the full period is twice
        // that over half of it; the full sum is kept for clarity.
        let m = points(ax);
        let step = 2.0 * PI / m as f64;
        let mut sum = 0.0;
        for j in 0..m {
            let tau = j as f64 * step;
            sum += (tau - ax * tau.sin()).cos();
        }
        sum / m as f64
    };
    if x < 0.0 { -value } else { value }
}

/// Trapezoidal points for `J_1(x)`: the aliased terms `J_{m -+ 1}(x)` decay
/// like the Airy function beyond the turning point, over a width
/// `(x/2)^(1/3)`; 16 such widths plus 40 put them below 1e-17.
fn points(x: f64) -> usize {
    (x + 16.0 * (x / 2.0).cbrt()).ceil() as usize + 40
}

/// Hankel's expansion of `J_1(x)` for large positive `x`.
fn asymptotic(x: f64) -> f64 {
    let mu = 4.0;
    let z = 8.0 * x;
    // P and Q series: terms (mu - 1)(mu - 9)... / (k! (8x)^k).
    let mut p = 1.0;
    let mut q = 0.0;
    let mut term = 1.0;
    for k in 1..=10 {
        let odd = (2 * k - 1) as f64;
        term *= (mu - odd * odd) / (k as f64 * z);
        if k % 2 == 1 {
            // k = 1, 3, 5...: Q terms with alternating signs.
            let sign = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
            q += sign * term;
        } else {
            let sign = if (k / 2) % 2 == 1 { -1.0 } else { 1.0 };
            p += sign * term;
        }
    }
    let chi = x - 0.75 * PI;
    (2.0 / (PI * x)).sqrt() * (p * chi.cos() - q * chi.sin())
}

#[cfg(test)]
mod tests {
    use super::bessel_j1;

    /// Reference values from Abramowitz & Stegun Table 9.1 and the first
    /// zeros from Table 9.5 (j_{1,1} = 3.8317059702, j_{1,2} = 7.0155866698).
    #[test]
    fn j1_matches_tabulated_values() {
        let table = [
            (0.0, 0.0),
            (0.5, 0.242_268_457_674_873_9),
            (1.0, 0.440_050_585_744_933_5),
            (2.0, 0.576_724_807_756_873_4),
            (5.0, -0.327_579_137_591_465_2),
            (10.0, 0.043_472_746_168_861_44),
            (20.0, 0.066_833_124_175_850_05),
        ];
        for (x, j1) in table {
            assert!(
                (bessel_j1(x) - j1).abs() < 1e-14,
                "J1({x}) = {}",
                bessel_j1(x)
            );
            assert!((bessel_j1(-x) + j1).abs() < 1e-14);
        }
        assert!(bessel_j1(3.831_705_970_207_512).abs() < 1e-14);
        assert!(bessel_j1(7.015_586_669_815_619).abs() < 1e-14);
    }

    /// Both branches agree where they meet (the asymptotic one starts at 2000).
    #[test]
    fn j1_branches_agree_at_the_switch() {
        for x in [1500.0, 1999.0, 2000.0] {
            let direct = {
                let m = super::points(x);
                let step = 2.0 * std::f64::consts::PI / m as f64;
                (0..m)
                    .map(|j| {
                        let t = j as f64 * step;
                        (t - x * t.sin()).cos()
                    })
                    .sum::<f64>()
                    / m as f64
            };
            assert!((super::asymptotic(x) - direct).abs() < 1e-13, "x = {x}");
        }
    }
}
