//! Partitioned (element-wise) damped BFGS approximation of the Lagrangian Hessian.
//!
//! The Lagrangian of a collocation NLP is partially separable, `L = sum_e L_e(x[I_e])`
//! (Griewank & Toint 1982, "Partitioned variable metric updates for large structured optimization
//! problems", Numer. Math. 39). Each element keeps a small dense positive-definite matrix `B_e`,
//! updated by Powell's damped BFGS formula (Nocedal & Wright 2006, Procedure 18.2), so the
//! assembled Hessian keeps the sparsity of the element structure.

/// Element-wise damped BFGS state.
pub(crate) struct PartitionedBfgs {
    /// Variable indices (full NLP indices) of every element.
    pub elements: Vec<Vec<usize>>,
    /// Dense column-major `B_e`.
    blocks: Vec<Vec<f64>>,
    updated: Vec<bool>,
}

impl PartitionedBfgs {
    pub fn new(elements: Vec<Vec<usize>>) -> Self {
        let blocks = elements
            .iter()
            .map(|e| {
                let n = e.len();
                let mut b = vec![0.0; n * n];
                for i in 0..n {
                    b[i * n + i] = 1.0;
                }
                b
            })
            .collect();
        let updated = vec![false; elements.len()];
        Self {
            elements,
            blocks,
            updated,
        }
    }

    /// Lower-triangle structure `(row, col)` in full indices, element after element.
    pub fn structure(&self) -> Vec<(usize, usize)> {
        let mut s = Vec::new();
        for e in &self.elements {
            for (a, &i) in e.iter().enumerate() {
                for &j in &e[..=a] {
                    s.push(if i >= j { (i, j) } else { (j, i) });
                }
            }
        }
        s
    }

    /// Values in the order of [`PartitionedBfgs::structure`].
    pub fn values(&self, out: &mut [f64]) {
        let mut k = 0;
        for (e, b) in self.elements.iter().zip(&self.blocks) {
            let n = e.len();
            for a in 0..n {
                for c in 0..=a {
                    out[k] = b[c * n + a];
                    k += 1;
                }
            }
        }
    }

    /// Damped BFGS update of element `e` with step `s` and gradient change `y`
    /// (Nocedal & Wright 2006, Procedure 18.2: `r = theta y + (1 - theta) B s` with
    /// `theta = 1` if `s^T y >= 0.2 s^T B s`, else `0.8 s^T B s / (s^T B s - s^T y)`).
    pub fn update(&mut self, e: usize, s: &[f64], y: &[f64]) {
        let n = s.len();
        let ss: f64 = s.iter().map(|v| v * v).sum();
        if ss <= 1e-300 {
            return;
        }
        let sy: f64 = s.iter().zip(y).map(|(a, b)| a * b).sum();
        let b = &mut self.blocks[e];
        if !self.updated[e] {
            // Initial scaling B_0 = (y^T y / s^T y) I (Nocedal & Wright 2006, Eq. 6.20).
            let yy: f64 = y.iter().map(|v| v * v).sum();
            if sy > 1e-12 * ss.sqrt() * yy.sqrt() && yy > 0.0 {
                let g = (yy / sy).clamp(1e-6, 1e6);
                for i in 0..n {
                    b[i * n + i] = g;
                }
            }
            self.updated[e] = true;
        }
        let mut bs = vec![0.0; n];
        for c in 0..n {
            let sc = s[c];
            if sc != 0.0 {
                for r in 0..n {
                    bs[r] += b[c * n + r] * sc;
                }
            }
        }
        let sbs: f64 = s.iter().zip(&bs).map(|(a, b)| a * b).sum();
        if sbs <= 1e-300 || !sbs.is_finite() || !sy.is_finite() {
            return;
        }
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        let r: Vec<f64> = y
            .iter()
            .zip(&bs)
            .map(|(yi, bsi)| theta * yi + (1.0 - theta) * bsi)
            .collect();
        let sr: f64 = s.iter().zip(&r).map(|(a, b)| a * b).sum();
        if sr <= 1e-300 {
            return;
        }
        let rn: f64 = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if sr <= 1e-10 * ss.sqrt() * rn {
            return; // ill-conditioned update: skip (Nocedal & Wright 2006, Section 6.1 safeguards)
        }
        let old = b.clone();
        for c in 0..n {
            for rr in 0..n {
                b[c * n + rr] += -bs[rr] * bs[c] / sbs + r[rr] * r[c] / sr;
            }
        }
        // The update is positive definite in exact arithmetic; verify numerically with a Cholesky
        // factorisation and keep the previous matrix if rounding destroyed definiteness.
        if !is_positive_definite(b, n) {
            b.copy_from_slice(&old);
        }
    }
}

/// Dense Cholesky test of a column-major symmetric matrix.
fn is_positive_definite(a: &[f64], n: usize) -> bool {
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= l[k * n + j] * l[k * n + j];
        }
        if !(d > 1e-14 * a[j * n + j].abs().max(f64::MIN_POSITIVE)) {
            return false;
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut v = a[j * n + i];
            for k in 0..j {
                v -= l[k * n + i] * l[k * n + j];
            }
            l[j * n + i] = v / d;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bfgs_satisfies_secant_equation() {
        let mut q = PartitionedBfgs::new(vec![vec![0, 1]]);
        // Quadratic with Hessian [[3,1],[1,2]]: y = H s.
        let s = [0.5, -0.2];
        let y = [3.0 * 0.5 - 0.2, 0.5 - 0.4];
        q.update(0, &s, &y);
        let mut v = [0.0; 3];
        q.values(&mut v);
        // B s == y (secant) for the undamped update.
        let bs0 = v[0] * s[0] + v[1] * s[1];
        let bs1 = v[1] * s[0] + v[2] * s[1];
        assert!((bs0 - y[0]).abs() < 1e-12 && (bs1 - y[1]).abs() < 1e-12);
    }
}
