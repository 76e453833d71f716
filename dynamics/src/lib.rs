//! Rigid-body dynamics of a serial manipulator, `M(q) q̈ + C(q, q̇) q̇ + G(q) = τ`.
//!
//! One algorithm per module, each a forward and a backward pass named as in Featherstone's
//! *Rigid Body Dynamics Algorithms* (2008): [`rnea`], [`modified_rnea`] (the
//! Christoffel-consistent `M y + C x + G` of Slotine–Li / Echeandia–Wensing), [`crba`],
//! [`coriolis_matrix`], [`gravity`], [`forward_dynamics`] (ABA or Cholesky), energies and the
//! [`regressor`]; models from URDF ([`urdf`]), MJCF ([`mjcf`]), rmc's TOML ([`toml_model`]) or
//! the built-ins, each joint with its armature (in `M`), damping and frictionloss ([`JointDynamics`]). A [`Model`] is immutable; a [`Workspace`] holds the scratch buffers, so the
//! calls allocate nothing.
//!
//! ```
//! use rmc_dynamics::{builtin, joint_vector, rnea, Workspace};
//! let model = builtin("kelly-2link").unwrap();
//! let mut ws = Workspace::new();
//! let q = joint_vector(&[0.3, -0.5]);
//! let zero = joint_vector(&[0.0, 0.0]);
//! let tau = rnea(&model, &mut ws, &q, &zero, &zero); // = G(q)
//! assert!(tau[0] > 0.0);
//! ```

pub mod aligned;
pub mod builtin;
pub mod coriolis;
pub mod crba;
pub mod energy;
pub mod error;
pub mod forward;
pub mod kinematics;
pub mod mjcf;
pub mod model;
pub mod regressor;
pub mod rnea;
pub mod spatial;
pub mod toml_model;
pub mod trig;
pub mod uncertainty;
pub mod urdf;
pub mod workspace;

pub use builtin::{BUILTIN_NAMES, builtin};
pub use coriolis::coriolis_matrix;
pub use crba::{crba, crba_avx2, crba_portable};
pub use energy::{kinetic_energy, potential_energy};
pub use error::ModelError;
pub use forward::{forward_dynamics, forward_dynamics_aba, forward_dynamics_cholesky};
pub use kinematics::{body_poses, tip_pose};
pub use mjcf::MjcfOptions;
pub use model::{
    DEFAULT_GRAVITY, Joint, JointDynamics, JointKind, JointLimits, JointMatrix, JointVector, MAX_JOINTS, Model,
    PARAMS_PER_BODY, Segment, SegmentJoint, joint_vector,
};
pub use regressor::regressor;
pub use rnea::{Gravity, bias, gravity, gravity_dense, modified_rnea, rnea, rnea_dense};
pub use spatial::{Force, Inertia, Mat3, Motion, SpatialInertia, Transform, Vec3};
pub use uncertainty::{BodyBox, JointBox, ParameterBox, PayloadBox};
pub use urdf::UrdfOptions;
pub use workspace::Workspace;

/// Where a model comes from, as a user names it on the command line or in a scenario file.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelSource {
    /// A built-in model by name (see [`BUILTIN_NAMES`]).
    Builtin(String),
    /// A URDF file and the chain to extract from it.
    Urdf(std::path::PathBuf, UrdfOptions),
    /// A model in rmc's TOML format.
    Toml(std::path::PathBuf),
    /// An MJCF (MuJoCo XML) file and the chain to extract from it.
    Mjcf(std::path::PathBuf, mjcf::MjcfOptions),
}

impl ModelSource {
    /// Loads the model.
    pub fn load(&self) -> Result<Model, ModelError> {
        match self {
            ModelSource::Builtin(name) => builtin(name),
            ModelSource::Urdf(path, opts) => urdf::load_file(path, opts),
            ModelSource::Toml(path) => toml_model::load_file(path),
            ModelSource::Mjcf(path, opts) => mjcf::load_file(path, opts),
        }
    }
}
