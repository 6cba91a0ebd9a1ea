//! The flexible four-bar: ground pivots O2 = (0, 0) and O4 = (l0, 0), a rigid crank of
//! length l1 driven at constant speed (th1 = theta0 + omega t), a flexible coupler of
//! length l2 and a rigid rocker of length l3.
//!
//! The coupler is the slider crank's rod (Euler-Bernoulli beam in a floating frame at
//! the crank pin A, pinned-pinned lateral modes sin(i pi s / l2), `crate::mechanism::shape`),
//! so its far end B stays on the frame's x axis at distance l2 from A: the frame's angle
//! th2 is the angle of the chord A B; optionally with the rod's axial field (the chord
//! then stretches by q_e) and geometric stiffening by the rod's two models (`model`).
//! Generalised coordinates p = (th1, th2, th3, q_1..q_N);
//! Lagrange's equations with multipliers for the two loop-closure constraints and the
//! drive (paper eqs. 1-5, with the four-bar's loop instead of the slider's):
//!
//! ```text
//! M(p) p'' + G(p)^T lambda = f(t, p, p'),   G(p) p'' = gamma(p, p')
//! phi = (l1 cos th1 + l2 cos th2 - l0 - l3 cos th3,
//!        l1 sin th1 + l2 sin th2 - l3 sin th3,
//!        th1 - theta0 - omega t)
//! ```
//!
//! - `kinematics`: closed-form position (law of cosines on the triangle A B O4), velocity
//!   and acceleration analysis, the assembly branch, full-rotation (Grashof) feasibility;
//! - `axial`: the coupler's axial force in the rigid motion (geometric stiffening);
//! - `model`: the index-1 system (M and f from the slider crank's `augmented` model,
//!   the four-bar's G and gamma; the Schur-complement solve and the projection of
//!   `augmented`; energy, joint forces);
//! - `reduced`: for a coupler without axial field, the elastic rows alone with the
//!   rigid motion in closed form (the slider crank's reduced rod equations; with the
//!   consistent stiffening, their second-order terms with the rocker's circle for the
//!   slider's line), four designs at a time in vector lanes;
//! - `rig`: the rig file (`mechanism = "four-bar"`) and its validation;
//! - `simulate`: integration and the sampled trajectory (CSV columns t, theta1, theta2,
//!   theta3, w_mid, q.., rates, lambda1..3, the joint forces, the drive torque, energies).
//!
//! References: Norton, *Design of Machinery* (position and velocity analysis of the
//! four-bar, open and crossed circuits); Shabana, *Dynamics of Multibody Systems*
//! (floating frame of reference, Lagrange multipliers); Hairer, Lubich & Wanner,
//! *Geometric Numerical Integration*, sec. IV.4 (coordinate projection).

pub mod axial;
pub mod body;
pub mod checks;
pub mod kinematics;
pub mod model;
pub mod reduced;
pub mod rig;
pub mod simulate;

pub use kinematics::{Branch, Geometry};
pub use rig::FourBarRig;
pub use simulate::{simulate, FourBarError, Sample, Trajectory};
