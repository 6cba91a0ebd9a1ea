//! Small dense kernels on fixed-size matrices, written out so that the compiler unrolls
//! them for the model's compile-time sizes (nalgebra's generic Cholesky is several times
//! slower at D = 5..13).

use nalgebra::SMatrix;

/// Solve `a x = b` in place for symmetric positive definite `a` by Cholesky
/// factorisation (a = L L^T, lower triangle of `a` used). Returns false, leaving `b`
/// unspecified, when `a` is not positive definite.
///
/// Always inlined, so that `a` is factorised where the caller built it (no copy) and the
/// loops unroll in the caller's context. Left to the inliner, it was called out of line
/// from `augmented::schur_solve` (+3-4 % instructions in the Simeon run).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops read like the textbook algorithm
pub(crate) fn cholesky_solve<const D: usize, const C: usize>(
    a: SMatrix<f64, D, D>,
    b: &mut SMatrix<f64, D, C>,
) -> bool {
    // Plain column-major arrays (l[col][row]): loops with constant bounds, no index checks.
    let mut l: [[f64; D]; D] = a.data.0;
    for j in 0..D {
        let mut d = l[j][j];
        for k in 0..j {
            d -= l[k][j] * l[k][j];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        l[j][j] = d;
        let inv = 1.0 / d;
        for i in j + 1..D {
            let mut s = l[j][i];
            for k in 0..j {
                s -= l[k][i] * l[k][j];
            }
            l[j][i] = s * inv;
        }
    }
    let x: &mut [[f64; D]; C] = &mut b.data.0;
    for col in x.iter_mut() {
        // forward: L y = b
        for i in 0..D {
            let mut s = col[i];
            for k in 0..i {
                s -= l[k][i] * col[k];
            }
            col[i] = s / l[i][i];
        }
        // backward: L^T x = y
        for i in (0..D).rev() {
            let mut s = col[i];
            for k in i + 1..D {
                s -= l[i][k] * col[k];
            }
            col[i] = s / l[i][i];
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, SMatrix};

    #[test]
    fn matches_nalgebra_and_detects_indefinite() {
        let r = Matrix4::new(
            2.0, 0.3, -0.1, 0.5, 0.1, 1.5, 0.2, -0.3, 0.0, 0.4, 3.0, 0.1, 0.2, 0.0, -0.5, 1.0,
        );
        let a = r * r.transpose() + Matrix4::identity();
        let b = SMatrix::<f64, 4, 2>::new(1.0, -2.0, 0.5, 3.0, -1.0, 0.0, 2.0, 1.0);
        let mut x = b;
        assert!(cholesky_solve(a, &mut x));
        let reference = a.cholesky().unwrap().solve(&b);
        assert!((x - reference).amax() < 1e-13);
        let mut y = b;
        assert!(!cholesky_solve(-a, &mut y));
    }
}
