//! The exact added-mass stage: MuJoCo 2.2.2 cannot carry an added-mass
//! matrix, so the fluid's reaction -(M_A nu_dot_r + c_A(nu_r)) is applied as
//! a generalised force computed from the acceleration it helps produce.
//!
//! Why exact and not lagged: the lateral added mass (k2 rho V = 9.6 kg) is
//! close to the vehicle's own 11.3 kg, so using last step's acceleration
//! gives a feedback gain near -1 per step and the sway/heave motion rings or
//! diverges. Instead, between `fwd_acceleration` and `step2`:
//!
//!   (M + J^T M_A J) qacc = f - J^T b,   b = M_A (Jdot qvel + omega x w_b) + c_A(nu_r)
//!
//! is solved densely (M from mj_fullM, f the smooth force with every other
//! force already in), and g = -J^T (M_A J qacc + b) goes into qfrc_applied.
//! MuJoCo then computes M^-1 (f + g), which is that same qacc, and
//! integrates it. J maps qvel to the hull's body-frame velocity
//! nu = [R^T v_origin; omega] at the envelope centre; for the free joint
//! that is J = [R^T 0; 0 I] on dofs 0..6, with Jdot qvel = [-omega x v_b; 0].
//! With a steady wind w (world), nu_r = nu - [R^T w; 0] and
//! d/dt(R^T w) = -omega x R^T w, hence the omega x w_b term; the time
//! derivative of the turbulence (and its Froude-Krylov force) is neglected.
//!
//! Preconditions: the hull's free joint owns dofs 0..6, its body frame
//! origin is the spheroid centre, no constraint is active (the blimp has no
//! contacts; joint limits are never reached by the commanded servo range),
//! and joint damping is zero (MuJoCo's Euler integrator would make it
//! implicit and change M).

use super::frames::BodyToWorld;
use super::lamb::AddedMass;
use super::PhysicsError;
use crate::mujoco::Data;

/// Per-step workspace of the added-mass solve.
#[derive(Clone, Debug)]
pub struct AddedMassSolver {
    pub added_mass: AddedMass,
    nv: usize,
    k: Vec<f64>,
    x: Vec<f64>,
}

/// What the solve found, for diagnostics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AddedMassTerms {
    /// Generalised added-mass force added to qfrc_applied[0..6].
    pub qfrc: [f64; 6],
    /// The hull's accelerations qacc[0..6] that MuJoCo will integrate.
    pub qacc: [f64; 6],
}

impl AddedMassSolver {
    pub fn new(added_mass: AddedMass, nv: usize) -> Self {
        AddedMassSolver { added_mass, nv, k: vec![0.0; nv * nv], x: vec![0.0; nv] }
    }

    /// Call after `step1` and `fwd_actuation`, with every other external
    /// force already in qfrc_applied (xfrc_applied must be zero); adds the
    /// added-mass force to qfrc_applied[0..6]. The smooth force is formed
    /// here as qfrc_passive + qfrc_actuator + qfrc_applied - qfrc_bias, the
    /// sum mj_fwdAcceleration makes. `rot` is the hull's xmat (body ->
    /// world), `wind_world_mps` the air velocity at the envelope
    /// centre.
    pub fn apply(
        &mut self,
        data: &mut Data,
        rot: &BodyToWorld,
        wind_world_mps: [f64; 3],
    ) -> Result<AddedMassTerms, PhysicsError> {
        let nv = self.nv;
        let d = &self.added_mass.diag;
        let qvel = data.qvel();
        let v_world = [qvel[0], qvel[1], qvel[2]];
        let omega = [qvel[3], qvel[4], qvel[5]];
        let v_b = rot.to_body(v_world);
        let w_b = rot.to_body(wind_world_mps);
        let v_r = sub(v_b, w_b);
        let c = self.added_mass.coriolis(v_r, omega);
        let ow = cross(omega, v_r);
        let b_lin = [c[0] - d[0] * ow[0], c[1] - d[1] * ow[1], c[2] - d[2] * ow[2]];
        let b_rot = [c[3], c[4], c[5]];

        data.full_mass_matrix_into(&mut self.k)?;
        // K = M + J^T M_A J: R diag(M_lin) R^T on the translational block.
        let translational = rot.diagonal_in_world([d[0], d[1], d[2]]);
        for i in 0..3 {
            for j in 0..3 {
                self.k[i * nv + j] += translational[(i, j)];
            }
            self.k[(3 + i) * nv + 3 + i] += d[3 + i];
        }
        if data.xfrc_applied().iter().any(|&x| x != 0.0) {
            return Err(PhysicsError::InvalidConfig(
                "the added-mass solve needs all external forces in qfrc_applied; xfrc_applied is not zero".into(),
            ));
        }
        {
            let (passive, actuator, applied, bias) =
                (data.qfrc_passive(), data.qfrc_actuator(), data.qfrc_applied(), data.qfrc_bias());
            for i in 0..nv {
                self.x[i] = passive[i] + actuator[i] + applied[i] - bias[i];
            }
        }
        let rb = rot.to_world(b_lin);
        for i in 0..3 {
            self.x[i] -= rb[i];
            self.x[3 + i] -= b_rot[i];
        }
        cholesky_solve(&mut self.k, &mut self.x, nv).map_err(|pivot| PhysicsError::Diverged {
            time_s: data.time_s(),
            reason: format!("mass matrix with added mass is not positive definite (pivot {pivot})"),
        })?;
        let qacc = [self.x[0], self.x[1], self.x[2], self.x[3], self.x[4], self.x[5]];
        let a_b = rot.to_body([qacc[0], qacc[1], qacc[2]]);
        let lam_lin = [d[0] * a_b[0] + b_lin[0], d[1] * a_b[1] + b_lin[1], d[2] * a_b[2] + b_lin[2]];
        let f_world = rot.to_world(lam_lin);
        let qfrc = [
            -f_world[0],
            -f_world[1],
            -f_world[2],
            -(d[3] * qacc[3] + b_rot[0]),
            -(d[4] * qacc[4] + b_rot[1]),
            -(d[5] * qacc[5] + b_rot[2]),
        ];
        if qfrc.iter().chain(&qacc).any(|x| !x.is_finite()) {
            return Err(PhysicsError::Diverged {
                time_s: data.time_s(),
                reason: "added-mass force is not finite".into(),
            });
        }
        for (a, g) in data.qfrc_applied_mut()[..6].iter_mut().zip(&qfrc) {
            *a += g;
        }
        Ok(AddedMassTerms { qfrc, qacc })
    }
}

/// In-place Cholesky factorisation and solve of the SPD system a x = b
/// (a row-major n x n, overwritten; b overwritten with x). Err(pivot) when
/// a is not positive definite.
pub fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> Result<(), usize> {
    for j in 0..n {
        let mut diag = a[j * n + j];
        for k in 0..j {
            diag -= a[j * n + k] * a[j * n + k];
        }
        if diag.is_nan() || diag <= 0.0 {
            return Err(j);
        }
        let ljj = diag.sqrt();
        a[j * n + j] = ljj;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / ljj;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_spd_systems() {
        // a = L L^T with a known L; x known.
        let l = [[2.0, 0.0, 0.0], [0.5, 1.5, 0.0], [-1.0, 0.25, 3.0]];
        let mut a = vec![0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                a[i * 3 + j] = (0..3).map(|k| l[i][k] * l[j][k]).sum();
            }
        }
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..3).map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum()).collect();
        cholesky_solve(&mut a.clone(), &mut b, 3).unwrap();
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-12);
        }
        let mut not_pd = vec![1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky_solve(&mut not_pd, &mut [0.0, 0.0], 2), Err(1));
    }
}
