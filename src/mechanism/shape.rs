//! Shape functions of the flexible rod and their integrals (paper eq. 3, the term
//! 1/2 int rho A |r_dot|^2 ds, and the Euler-Bernoulli strain energy).
//!
//! The rod lives in a floating frame attached at the crank pin with its x-axis along the
//! rod. A material point at arclength s in [0, l2] sits at local position
//! (s + u(s, t), v(s, t)) with
//! - lateral field v = sum_i q_i sin(i pi s / l2), i = 1..N (pinned-pinned modes, so the
//!   rod's far end stays on the floating x-axis);
//! - optional axial field u = q_m N_m(xi) + q_e N_e(xi), xi = s / l2, with the quadratic
//!   ansatz of the Simeon benchmark: N_m = 4 xi (1 - xi) (node at mid-span) and
//!   N_e = xi (2 xi - 1) (node at the far end, which enters the loop constraints).
//!
//! Every integral is evaluated in closed form; `pi` is a parameter so that the Simeon
//! test set's `pi = 3.1415927` quirk can be reproduced.
//!
//! Notation (rho A folded in where marked):
//! - `mass`      M_kl = rho A int (phi_u,k phi_u,l + phi_v,k phi_v,l) ds
//! - `stiffness` K_kl = E I int phi_v,k'' phi_v,l'' ds + E A int phi_u,k' phi_u,l' ds
//! - `a_k = rho A int phi_u,k ds`, `b_k = rho A int phi_v,k ds`
//! - `su_k = rho A int s phi_u,k ds`, `sv_k = rho A int s phi_v,k ds`
//! - `coupling` B_kl = rho A int (phi_u,k phi_v,l - phi_v,k phi_u,l) ds (antisymmetric)
//! - `geometric[j]` G^j_kl = int s^j phi_v,k' phi_v,l' ds, j = 0, 1, 2, so that an axial
//!   force N(s) = n0 + n1 s + n2 s^2 gives the geometric stiffness sum_j n_j G^j.

use nalgebra::{DMatrix, DVector};

/// Physical data the shape integrals need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RodSection {
    pub length: f64,
    pub density: f64,
    pub youngs_modulus: f64,
    pub width: f64,
    pub height: f64,
}

impl RodSection {
    pub fn area(&self) -> f64 {
        self.width * self.height
    }
    /// Second moment of area for bending in the plane of motion, b h^3 / 12.
    pub fn second_moment(&self) -> f64 {
        self.width * self.height.powi(3) / 12.0
    }
    pub fn mass(&self) -> f64 {
        self.density * self.area() * self.length
    }
}

/// Closed-form rod integrals for N lateral modes and an optional axial field.
#[derive(Debug, Clone, PartialEq)]
pub struct RodShape {
    pub lateral: usize,
    pub axial: bool,
    pub mass: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
    pub a: DVector<f64>,
    pub b: DVector<f64>,
    pub su: DVector<f64>,
    pub sv: DVector<f64>,
    pub coupling: DMatrix<f64>,
    pub geometric: [DMatrix<f64>; 3],
    /// phi_v,k(l2 / 2): the midpoint deflection is `mid_weights . q`.
    pub mid_weights: DVector<f64>,
}

/// (-1)^i as a float.
fn alt(i: usize) -> f64 {
    if i % 2 == 0 {
        1.0
    } else {
        -1.0
    }
}

/// int_0^1 xi^k sin(i pi xi) d xi for k = 0, 1, 2.
fn sin_moment(k: usize, i: usize, pi: f64) -> f64 {
    let a = i as f64 * pi;
    let c = alt(i); // cos(i pi)
    match k {
        0 => (1.0 - c) / a,
        1 => -c / a,
        2 => -c / a + 2.0 * (c - 1.0) / (a * a * a),
        _ => unreachable!("only moments 0..=2 are used"),
    }
}

/// int_0^1 xi^k cos(m pi xi) d xi for k = 0, 1, 2 and integer m >= 0.
fn cos_moment(k: usize, m: usize, pi: f64) -> f64 {
    if m == 0 {
        return 1.0 / (k as f64 + 1.0);
    }
    let a = m as f64 * pi;
    let c = alt(m);
    match k {
        0 => 0.0,
        1 => (c - 1.0) / (a * a),
        2 => 2.0 * c / (a * a),
        _ => unreachable!("only moments 0..=2 are used"),
    }
}

impl RodShape {
    /// Integrals for `lateral` sine modes, plus the two axial nodes when `axial`.
    /// `axial_mass_scale` multiplies the axial mass block (1 = consistent; Simeon: 15).
    pub fn new(
        sec: &RodSection,
        lateral: usize,
        axial: bool,
        axial_mass_scale: f64,
        pi: f64,
    ) -> Self {
        let n = lateral + if axial { 2 } else { 0 };
        let l = sec.length;
        let rho_a = sec.density * sec.area();
        let ei = sec.youngs_modulus * sec.second_moment();
        let ea = sec.youngs_modulus * sec.area();
        let mut s = Self {
            lateral,
            axial,
            mass: DMatrix::zeros(n, n),
            stiffness: DMatrix::zeros(n, n),
            a: DVector::zeros(n),
            b: DVector::zeros(n),
            su: DVector::zeros(n),
            sv: DVector::zeros(n),
            coupling: DMatrix::zeros(n, n),
            geometric: [
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, n),
            ],
            mid_weights: DVector::zeros(n),
        };
        for k in 0..lateral {
            let i = k + 1;
            let w = i as f64 * pi / l;
            s.mass[(k, k)] = rho_a * l / 2.0;
            s.stiffness[(k, k)] = ei * w.powi(4) * l / 2.0;
            s.b[k] = rho_a * l * sin_moment(0, i, pi);
            s.sv[k] = rho_a * l * l * sin_moment(1, i, pi);
            s.mid_weights[k] = [0.0, 1.0, 0.0, -1.0][i % 4]; // sin(i pi / 2)
            for m in 0..lateral {
                let j = m + 1;
                for (deg, g) in s.geometric.iter_mut().enumerate() {
                    // int s^deg (i pi / l)(j pi / l) cos(i pi xi) cos(j pi xi) ds
                    let prod =
                        0.5 * (cos_moment(deg, i.abs_diff(j), pi) + cos_moment(deg, i + j, pi));
                    g[(k, m)] = (i * j) as f64 * pi * pi * l.powi(deg as i32 - 1) * prod;
                }
            }
        }
        if axial {
            s.add_axial(rho_a, ea, l, axial_mass_scale, pi);
        }
        s
    }

    fn add_axial(&mut self, rho_a: f64, ea: f64, l: f64, scale: f64, pi: f64) {
        let (m, e) = (self.lateral, self.lateral + 1);
        // Consistent quadratic-element mass rho A l / 15 [[8, 1], [1, 2]] and stiffness
        // E A / (3 l) [[16, -8], [-8, 7]] (Simeon benchmark ansatz).
        let fm = scale * rho_a * l / 15.0;
        self.mass[(m, m)] = 8.0 * fm;
        self.mass[(m, e)] = fm;
        self.mass[(e, m)] = fm;
        self.mass[(e, e)] = 2.0 * fm;
        let fk = ea / (3.0 * l);
        self.stiffness[(m, m)] = 16.0 * fk;
        self.stiffness[(m, e)] = -8.0 * fk;
        self.stiffness[(e, m)] = -8.0 * fk;
        self.stiffness[(e, e)] = 7.0 * fk;
        // int N_m = 2/3, int N_e = 1/6, int xi N_m = 1/3, int xi N_e = 1/6.
        self.a[m] = rho_a * l * 2.0 / 3.0;
        self.a[e] = rho_a * l / 6.0;
        self.su[m] = rho_a * l * l / 3.0;
        self.su[e] = rho_a * l * l / 6.0;
        for k in 0..self.lateral {
            let i = k + 1;
            let (j1, j2) = (sin_moment(1, i, pi), sin_moment(2, i, pi));
            let n_m = 4.0 * j1 - 4.0 * j2; // int N_m sin(i pi xi)
            let n_e = 2.0 * j2 - j1; // int N_e sin(i pi xi)
            for (node, val) in [(m, n_m), (e, n_e)] {
                self.coupling[(node, k)] = rho_a * l * val;
                self.coupling[(k, node)] = -rho_a * l * val;
            }
        }
    }

    pub fn dofs(&self) -> usize {
        self.lateral + if self.axial { 2 } else { 0 }
    }

    /// The least inertia about the pin end that a rod of mass `mass`, first moment
    /// `first_moment` about the pin and these modes can be given: the rod's mass matrix
    /// in its floating frame, over (pin x, pin y, angle, q) at q = 0,
    ///
    /// ```text
    /// [ m   0   0   a^T  ]
    /// [ 0   m   s   b^T  ]
    /// [ 0   s   J   sv^T ]
    /// [ a   b   sv  M    ]
    /// ```
    ///
    /// is positive definite exactly when J > w^T N^-1 w, with w = (0, s, sv) and N the
    /// matrix without the angle's row and column (its Schur complement). A rigid rod
    /// gives s^2 / m (the parallel-axis theorem: m l^2 / 4 for a uniform one); the modes
    /// carry part of the rotation's inertia and raise it. `None` if N is singular.
    pub fn least_inertia(&self, mass: f64, first_moment: f64) -> Option<f64> {
        let n = self.dofs();
        let mut big = DMatrix::zeros(n + 2, n + 2);
        big[(0, 0)] = mass;
        big[(1, 1)] = mass;
        let mut w = DVector::zeros(n + 2);
        w[1] = first_moment;
        for k in 0..n {
            big[(0, 2 + k)] = self.a[k];
            big[(2 + k, 0)] = self.a[k];
            big[(1, 2 + k)] = self.b[k];
            big[(2 + k, 1)] = self.b[k];
            w[2 + k] = self.sv[k];
        }
        big.view_mut((2, 2), (n, n)).copy_from(&self.mass);
        let x = big.cholesky()?.solve(&w);
        Some(w.dot(&x))
    }

    /// Index (among the elastic coordinates) of the axial far-end node, if any.
    pub fn axial_end(&self) -> Option<usize> {
        self.axial.then_some(self.lateral + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// pi as written in the Simeon test set's elastic matrices (a quirk, on purpose).
    #[allow(clippy::approx_constant)]
    const SIMEON_PI: f64 = 3.1415927;

    fn simeon() -> RodShape {
        let sec = RodSection {
            length: 0.3,
            density: 7870.0,
            youngs_modulus: 0.2e12,
            width: 0.008,
            height: 0.008,
        };
        RodShape::new(&sec, 2, true, 15.0, SIMEON_PI)
    }

    /// The least inertia: m l^2 / 4 for a rigid rod (the parallel-axis theorem), raised
    /// by every antisymmetric mode (even i: they carry part of the rotation about the
    /// rod's centre; the symmetric ones carry none) and below the uniform rod's
    /// m l^2 / 3, which the modes approach.
    #[test]
    fn least_inertia_runs_from_parallel_axis_towards_the_uniform_rod() {
        let sec = RodSection {
            length: 0.35,
            density: 2770.0,
            youngs_modulus: 7.1e10,
            width: 0.008,
            height: 0.008,
        };
        let (m, l) = (sec.mass(), sec.length);
        let least = |n: usize, axial: bool| {
            RodShape::new(&sec, n, axial, 1.0, std::f64::consts::PI)
                .least_inertia(m, m * l / 2.0)
                .unwrap()
        };
        assert!((least(0, false) / (m * l * l / 4.0) - 1.0).abs() < 1e-12);
        let mut last = least(0, false);
        for n in 1..=12 {
            let j = least(n, false);
            let raised = if n % 2 == 0 {
                j > last * (1.0 + 1e-6)
            } else {
                (j / last - 1.0).abs() < 1e-12
            };
            assert!(raised && j < m * l * l / 3.0, "{n} modes: {j} after {last}");
            // the axial field carries no rotation: the same bound
            assert!((least(n, true) / j - 1.0).abs() < 1e-9, "{n} modes, axial");
            last = j;
        }
        assert!(last > 0.97 * m * l * l / 3.0, "{last}");
    }

    /// The closed forms reproduce the Simeon test set's FE matrices (crank.f, 1998).
    #[test]
    fn matches_simeon_matrices() {
        let s = simeon();
        let pi = SIMEON_PI;
        let (rho, bh, l) = (7870.0, 0.008 * 0.008, 0.3);
        let facm = rho * bh * l;
        let fack = 0.2e12 * bh / l;
        let facb = bh * l;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs().max(1e-300);
        assert!(close(s.mass[(0, 0)], 0.5 * facm));
        assert!(close(s.mass[(2, 2)], 8.0 * facm));
        assert!(close(s.mass[(2, 3)], facm));
        assert!(close(s.mass[(3, 3)], 2.0 * facm));
        assert!(close(
            s.stiffness[(0, 0)],
            fack * pi.powi(4) / 24.0 * (0.008f64 / l).powi(2)
        ));
        assert!(close(
            s.stiffness[(1, 1)],
            fack * pi.powi(4) * 2.0 / 3.0 * (0.008f64 / l).powi(2)
        ));
        assert!(close(s.stiffness[(2, 3)], -fack * 8.0 / 3.0));
        assert!(close(s.stiffness[(3, 3)], fack * 7.0 / 3.0));
        assert!(close(s.coupling[(0, 2)], -rho * facb * 16.0 / pi.powi(3)));
        assert!(close(
            s.coupling[(0, 3)],
            rho * facb * (8.0 / pi.powi(3) - 1.0 / pi)
        ));
        assert!(close(s.coupling[(1, 3)], rho * facb * 0.5 / pi));
        assert!(s.coupling[(1, 2)].abs() < 1e-18);
        assert!(close(s.a[2], rho * facb * 2.0 / 3.0));
        assert!(close(s.b[0], rho * facb * 2.0 / pi));
        assert!(s.b[1].abs() < 1e-18);
        assert!(close(s.su[3], rho * l * facb / 6.0));
        assert!(close(s.sv[0], rho * l * facb / pi));
        assert!(close(s.sv[1], -rho * l * facb * 0.5 / pi));
    }

    /// Geometric matrices against a composite Gauss quadrature of the definition.
    #[test]
    fn geometric_matrices_match_quadrature() {
        let pi = std::f64::consts::PI;
        let sec = RodSection {
            length: 0.35,
            density: 7870.0,
            youngs_modulus: 2e11,
            width: 0.008,
            height: 0.008,
        };
        let s = RodShape::new(&sec, 4, false, 1.0, pi);
        let l = sec.length;
        let dphi = |i: usize, x: f64| (i as f64 * pi / l) * (i as f64 * pi * x / l).cos();
        for deg in 0..3 {
            for i in 1..=4 {
                for j in 1..=4 {
                    let q = quad(|x| x.powi(deg as i32) * dphi(i, x) * dphi(j, x), 0.0, l);
                    let g = s.geometric[deg][(i - 1, j - 1)];
                    assert!(
                        (g - q).abs() < 1e-9 * (1.0 + q.abs()),
                        "G{deg}[{i},{j}] {g} vs {q}"
                    );
                }
            }
        }
    }

    /// 5-point Gauss-Legendre on 200 panels.
    pub(crate) fn quad(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let x = [
            0.0,
            0.538_469_310_105_683_1,
            -0.538_469_310_105_683_1,
            0.906_179_845_938_664,
            -0.906_179_845_938_664,
        ];
        let w = [
            0.568_888_888_888_888_9,
            0.478_628_670_499_366_5,
            0.478_628_670_499_366_5,
            0.236_926_885_056_189_1,
            0.236_926_885_056_189_1,
        ];
        let n = 200;
        let h = (b - a) / n as f64;
        (0..n)
            .map(|p| {
                let m = a + (p as f64 + 0.5) * h;
                (0..5).map(|k| w[k] * f(m + 0.5 * h * x[k])).sum::<f64>() * 0.5 * h
            })
            .sum()
    }
}
