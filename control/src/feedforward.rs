//! The paper's feedforward `M0(q_d) ë_r + C0(q_d, q̇_d) ė_r + G0(q_d)`, tabulated along a known
//! trajectory before activation (contribution 3 of the paper) or computed online.
use crate::gains::Gains;
use crate::trajectory::{Desired, Trajectory};
use rmc_dynamics::{
    Gravity, JointMatrix, JointVector, Model, Workspace, coriolis_matrix, crba, gravity, modified_rnea,
};

/// The tabulated `q_d, q̇_d, q̈_d, M0, C0, G0` at every control sample `k` of `[0, len·P)`;
/// sample `k ≥ len` wraps (`periodic`) or holds the last row.
#[derive(Clone, Debug)]
pub struct FeedforwardTable {
    n: usize,
    stride: usize,
    len: usize,
    periodic: bool,
    data: Vec<f64>,
}

impl FeedforwardTable {
    /// Tabulates `samples` rows at period `dt` with the nominal model.
    pub fn build(model: &Model, traj: &Trajectory, dt: f64, samples: usize, periodic: bool) -> FeedforwardTable {
        let n = model.dof();
        let stride = 4 * n + 2 * n * n;
        let len = samples.max(1);
        let mut data = vec![0.0; stride * len];
        let mut ws = Workspace::new();
        let (mut m, mut c) = (JointMatrix::zeros(), JointMatrix::zeros());
        for k in 0..len {
            let d = crate::laws::Sampled::sample(traj, dt, k as u64);
            crba(model, &mut ws, &d.q, &mut m);
            coriolis_matrix(model, &mut ws, &d.q, &d.qd, &mut c);
            let g = gravity(model, &mut ws, &d.q);
            let row = &mut data[k * stride..(k + 1) * stride];
            for i in 0..n {
                row[i] = d.q[i];
                row[n + i] = d.qd[i];
                row[2 * n + i] = d.qdd[i];
                row[3 * n + i] = g[i];
                for j in 0..n {
                    row[4 * n + i * n + j] = m[(i, j)];
                    row[4 * n + n * n + i * n + j] = c[(i, j)];
                }
            }
        }
        FeedforwardTable { n, stride, len, periodic, data }
    }

    /// Rows in the table.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether the table is empty (never: at least one row).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Bytes of the table.
    pub fn bytes(&self) -> usize {
        self.data.len() * 8
    }

    #[inline]
    fn row(&self, k: u64) -> &[f64] {
        let i = if (k as usize) < self.len {
            k as usize
        } else if self.periodic {
            (k % self.len as u64) as usize
        } else {
            self.len - 1
        };
        &self.data[i * self.stride..(i + 1) * self.stride]
    }

    /// The desired state at sample `k`.
    #[inline]
    pub fn desired(&self, k: u64) -> Desired {
        let r = self.row(k);
        let n = self.n;
        let mut d = Desired::default();
        for i in 0..n {
            d.q[i] = r[i];
            d.qd[i] = r[n + i];
            d.qdd[i] = r[2 * n + i];
        }
        if !self.periodic && k as usize >= self.len {
            d.qd = JointVector::zeros();
            d.qdd = JointVector::zeros();
        }
        d
    }

    /// The paper's law fused with the table lookup (one pass for the errors, one for the two
    /// mat-vecs): `T = M0 ë_r + C0 ė_r + G0 − (K_a + ‖e‖² K_c) e_s` at sample `k`, with
    /// `ė_r = q̇_d − Λe`, `ë_r = q̈_d − Λė`, `e_s = ė + Λe` (diagonal gains). After the end of a
    /// non-periodic table the reference rests at its last point: `q̇_d = q̈_d = 0`, so
    /// `C0(q_d, 0) = 0` and only `M0 ë_r + G0` remain.
    #[inline]
    pub fn paper_torque(&self, k: u64, q: &JointVector, qd: &JointVector, g: &Gains) -> JointVector {
        let r = self.row(k);
        let n = self.n;
        let hold = !self.periodic && k as usize >= self.len;
        let (mut er_d, mut er_dd, mut es) = ([0.0f64; 16], [0.0f64; 16], [0.0f64; 16]);
        let mut e2 = 0.0;
        for i in 0..n.min(16) {
            let (qdi, qddi) = if hold { (0.0, 0.0) } else { (r[n + i], r[2 * n + i]) };
            let e = q[i] - r[i];
            let ed = qd[i] - qdi;
            e2 += e * e;
            er_d[i] = qdi - g.mu[i] * e;
            er_dd[i] = qddi - g.mu[i] * ed;
            es[i] = ed + g.mu[i] * e;
        }
        let (m, c) = (&r[4 * n..4 * n + n * n], &r[4 * n + n * n..4 * n + 2 * n * n]);
        let mut out = JointVector::zeros();
        for i in 0..n.min(16) {
            let (mr, cr) = (&m[i * n..(i + 1) * n], &c[i * n..(i + 1) * n]);
            let mut acc = r[3 * n + i] - (g.k_a[i] + g.k_c[i] * e2) * es[i];
            for j in 0..n {
                acc += mr[j] * er_dd[j];
                if !hold {
                    acc += cr[j] * er_d[j];
                }
            }
            out[i] = acc;
        }
        out
    }
}

/// Online feedforward: one modified-RNEA pass `M0(q_d) y + C0(q_d, q̇_d) x + G0(q_d)`.
#[inline]
pub fn online(model: &Model, ws: &mut Workspace, d: &Desired, x: &JointVector, y: &JointVector) -> JointVector {
    modified_rnea(model, ws, &d.q, &d.qd, x, y, Gravity::On)
}
