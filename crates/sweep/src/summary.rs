//! The study's summary: for each claim margin the share of cases in which
//! the claim holds with its Wilson interval, the spread of every quantity,
//! and the rank correlation of each quantity with each varied parameter.

use std::fmt::Write as _;

use crate::{Record, Study};

/// The normal quantile of a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval (Wilson 1927) of a binomial proportion: `k`
/// successes in `n` trials, at the normal quantile `z` (1.96 for 95 %).
/// Returns `[lower, upper]`; `[0, 1]` for `n = 0`. Unlike the normal
/// approximation it stays inside `[0, 1]` and is not degenerate at `k = 0`
/// or `k = n`.
#[must_use]
pub fn wilson(k: usize, n: usize, z: f64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let n = n as f64;
    let p = k as f64 / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// Ranks (1-based, ties get their average rank).
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && x[order[j + 1]].total_cmp(&x[order[i]]).is_eq() {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &o in &order[i..=j] {
            r[o] = avg;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation of `x` and `y` (the Pearson correlation of
/// their ranks); NaN when either is constant or has fewer than 3 values.
#[must_use]
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    if x.len() != y.len() || x.len() < 3 {
        return f64::NAN;
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        f64::NAN
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

fn num(x: f64) -> String {
    if x.is_nan() {
        "-".into()
    } else {
        format!("{x:+.3}")
    }
}

/// The summary (Markdown) of the records of `study`, given in case order.
/// Claim margins are the quantities `c1`..`c6`: a claim holds in a case
/// when its margin is positive; cases where it was not evaluated (NaN) or
/// whose run failed are counted apart.
#[must_use]
pub fn summary(study: &Study, records: &[&Record]) -> String {
    let mut s = String::new();
    let f = study.file();
    let _ = writeln!(s, "# Study `{}`\n", f.name);
    if !f.description.is_empty() {
        let _ = writeln!(s, "{}\n", f.description);
    }
    let failed = records.iter().filter(|r| r.error.is_some()).count();
    let _ = writeln!(
        s,
        "{} cases (study digest {}), {} failed.\n",
        records.len(),
        study.digest(),
        failed
    );
    let quantities = study.quantities();
    let column = |q: usize| -> Vec<f64> {
        records
            .iter()
            .filter(|r| r.error.is_none())
            .map(|r| r.values[q])
            .collect()
    };
    let claims: Vec<usize> = (0..quantities.len())
        .filter(|&q| quantities[q].starts_with('c'))
        .collect();
    if !claims.is_empty() {
        let _ = writeln!(
            s,
            "| claim | holds (margin > 0) | share | 95 % Wilson interval | not evaluated |\n|---|---|---|---|---|"
        );
        for &q in &claims {
            let col = column(q);
            let evaluated: Vec<f64> = col.iter().copied().filter(|x| !x.is_nan()).collect();
            let k = evaluated.iter().filter(|x| **x > 0.0).count();
            let n = evaluated.len();
            let [lo, hi] = wilson(k, n, Z95);
            let share = if n > 0 { k as f64 / n as f64 } else { f64::NAN };
            let _ = writeln!(
                s,
                "| {} | {k}/{n} | {:.1} % | {:.1}-{:.1} % | {} |",
                quantities[q].to_uppercase(),
                100.0 * share,
                100.0 * lo,
                100.0 * hi,
                col.len() - n
            );
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "| quantity | min | 5 % | median | 95 % | max |\n|---|---|---|---|---|---|"
    );
    for (q, name) in quantities.iter().enumerate() {
        let mut v: Vec<f64> = column(q).into_iter().filter(|x| !x.is_nan()).collect();
        v.sort_by(f64::total_cmp);
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} | {} |",
            num(quantile(&v, 0.0)),
            num(quantile(&v, 0.05)),
            num(quantile(&v, 0.5)),
            num(quantile(&v, 0.95)),
            num(quantile(&v, 1.0))
        );
    }
    let keys: Vec<&str> = study.parameter_keys().collect();
    if !keys.is_empty() {
        let _ = writeln!(
            s,
            "\nSpearman rank correlation of each quantity with each varied parameter:\n"
        );
        let mut header = String::from("| parameter |");
        let mut rule = String::from("|---|");
        for q in quantities {
            let _ = write!(header, " {q} |");
            rule.push_str("---|");
        }
        let _ = writeln!(s, "{header}\n{rule}");
        for (p, key) in keys.iter().enumerate() {
            let _ = write!(s, "| {key} |");
            for q in 0..quantities.len() {
                let (x, y): (Vec<f64>, Vec<f64>) = records
                    .iter()
                    .filter(|r| r.error.is_none() && !r.values[q].is_nan())
                    .map(|r| (r.params[p], r.values[q]))
                    .unzip();
                let _ = write!(s, " {} |", num(spearman(&x, &y)));
            }
            s.push('\n');
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values: Newcombe (1998), Stat. Med. 17, 857-872, table I,
    /// method 3 (Wilson score interval without continuity correction), to
    /// the table's 4 digits: 81/263 -> [0.2553, 0.3662], 0/10 -> [0, 0.2775].
    #[test]
    fn wilson_interval_matches_newcombe_table() {
        let [lo, hi] = wilson(81, 263, Z95);
        assert!((lo - 0.2553).abs() < 5e-5, "{lo}");
        assert!((hi - 0.3662).abs() < 5e-5, "{hi}");
        let [lo, hi] = wilson(0, 10, Z95);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 5e-5, "{lo} {hi}");
    }

    #[test]
    fn spearman_of_a_monotone_map_is_one_and_ties_are_averaged() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let y = [1.0, 8.0, 27.0, 64.0];
        assert!((spearman(&x, &y) - 1.0).abs() < 1e-15);
        assert_eq!(ranks(&[2.0, 1.0, 2.0]), vec![2.5, 1.0, 2.5]);
        assert!(spearman(&x, &[1.0; 4]).is_nan());
    }
}
