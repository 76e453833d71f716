//! Rigorous enclosures of the model quantities of a serial chain (revolute and prismatic
//! joints) over boxes of configurations and of inertial parameters, with outward rounding, so
//! that neither the box nor floating-point error can make a bound too small.
//!
//! * [`interval`]: the interval type ([`Interval`], outward rounded `+ − × ÷ √ sqr exp sin cos`;
//!   the elementary functions by exact reduction and Taylor with remainder, no C library).
//! * [`scalar`]: the [`Scalar`] trait the algorithms are written over (`f64`, [`Interval`],
//!   forward-mode [`Dual`] for Jacobians).
//! * [`affine`]: affine arithmetic ([`Affine`]: the joint coordinates as shared noise symbols,
//!   rigorous rounding), the tighter enclosure of M, `C_k` and G over wide boxes.
//! * [`chain`]: M, the Christoffel `C_k`, C, G and the inverse dynamics in regressor form,
//!   generic over [`Scalar`] (Θ enters linearly, once per output, so an interval Θ box costs no
//!   dependency overestimation and non-physical boxes `Θ − Θ0` enclose mismatches directly).
//! * [`boxes`]: the interval API (`mass_matrix`, `christoffel`, `coriolis`, `gravity`,
//!   `inverse_dynamics`, their q-Jacobians, centred forms), with input checks.
//! * [`linalg`]: eigenvalue bounds of symmetric interval matrices, spectral-norm bounds,
//!   `|M⁻¹|` bounds.
//! * [`round`]: directed rounding of single float operations (`add_up`, `mul_down`, `norm_up`,
//!   …) for bounds formed from non-negative terms.
//! * [`bnb`]: branch and bound for the supremum of a scalar function over boxes.
//! * [`theorem1`]: the paper's ρ11…ρ14, σmax(M), σmin(M), rigorously.
//!
//! See `README.md` beside this crate for the choice of interval arithmetic and the figures.

pub mod affine;
pub mod bnb;
pub mod boxes;
pub mod chain;
pub mod interval;
pub mod linalg;
pub mod round;
pub mod scalar;
pub mod theorem1;

pub use affine::Affine;
pub use bnb::{BoundResult, SearchOptions, Split, maximize, minimize};
pub use boxes::{
    EnclosureError, IMatrix, IVector, ThetaBox, box_around, christoffel, christoffel_affine,
    christoffel_affine_and_natural, christoffel_centered, christoffel_jacobian_q, coriolis, coriolis_of, gravity,
    gravity_affine, gravity_centered, gravity_jacobian_q, inverse_dynamics, inverse_dynamics_affine,
    inverse_dynamics_jacobian_q, inverse_dynamics_jacobian_qd, mag, mag_vector, mass_matrix, mass_matrix_affine,
    mass_matrix_centered, mass_matrix_jacobian_q, midpoint, point_box, radius,
};
pub use chain::{Chain, Params};
pub use interval::Interval;
pub use linalg::{
    EigenBounds, inverse_enclosure, inverse_loewner_upper, inverse_magnitude_upper, is_positive_definite,
    nonneg_spectral_upper, spectral_norm_upper, symmetric_eigen_bounds, vector_norm_upper, vertex_min_eigen_lower,
};
pub use scalar::{Dual, Scalar};
