//! Dot products summed in a fixed order that the compiler vectorises: the
//! same bits on every machine, build and thread count.
//!
//! Element `k` of a product goes into lane `k mod 4`, each lane in order;
//! the lanes are added as `(l0 + l1) + (l2 + l3)`, then the tail (the last
//! `n mod 4` elements, summed in order from `-0.0`, as `Iterator::sum`
//! does). A single running sum would be bound by the addition's latency.

/// `a . b` over their common length, in the fixed order of the
/// [module documentation](self).
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let [d] = dot_rows([a], b);
    d
}

/// `R` dot products `rows[r] . x` (over the common length of `x` and each
/// row), each in the fixed order of [`dot`] (the same bits as `R` calls
/// of it), in one pass over `x`: the `4 R` running sums are independent
/// chains, so `R` products cost about what one costs alone while it waits
/// on the latency of its four. `R = 3` keeps the twelve sums in SSE2's
/// registers.
pub(crate) fn dot_rows<const R: usize>(rows: [&[f64]; R], x: &[f64]) -> [f64; R] {
    let n = rows.iter().fold(x.len(), |n, row| n.min(row.len()));
    let body = n - n % 4;
    let rows = rows.map(|row| &row[..n]);
    let mut lanes = [[0.0f64; 4]; R];
    for (c, xs) in x[..body].chunks_exact(4).enumerate() {
        for (acc, row) in lanes.iter_mut().zip(&rows) {
            let w = &row[4 * c..4 * c + 4];
            for l in 0..4 {
                acc[l] += w[l] * xs[l];
            }
        }
    }
    let mut out = [0.0; R];
    for ((o, acc), row) in out.iter_mut().zip(&lanes).zip(&rows) {
        let tail: f64 = row[body..]
            .iter()
            .zip(&x[body..n])
            .map(|(w, v)| w * v)
            .sum();
        *o = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order written out one term at a time, the reference both
    /// functions must equal bit for bit.
    fn reference(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len().min(b.len());
        let body = n - n % 4;
        let mut lanes = [0.0f64; 4];
        for k in 0..body {
            lanes[k % 4] += a[k] * b[k];
        }
        let mut tail = -0.0;
        for k in body..n {
            tail += a[k] * b[k];
        }
        (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
    }

    fn values(seed: u64, n: usize) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((s % 7) as i32 - 3)
            })
            .collect()
    }

    /// `dot` and every row of `dot_rows` are the reference's bits, for
    /// lengths with and without a tail.
    #[test]
    fn fused_products_are_the_fixed_order_bit_for_bit() {
        for n in [0usize, 1, 3, 4, 5, 8, 85, 255, 256] {
            let u = values(n as u64 + 1, 4 * n);
            let x = &u[3 * n..];
            let rows: [&[f64]; 3] = std::array::from_fn(|r| &u[r * n..(r + 1) * n]);
            let fused = dot_rows(rows, x);
            for (r, row) in rows.iter().enumerate() {
                let want = reference(row, x).to_bits();
                assert_eq!(fused[r].to_bits(), want, "n = {n}, row {r}");
                assert_eq!(dot(row, x).to_bits(), want, "n = {n}");
            }
        }
    }
}
