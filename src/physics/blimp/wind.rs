//! The wind stage: mean wind plus the Dryden gust (MIL-F-8785C, retuned to
//! altitude and airspeed at every sample), low-passed over the hull's length
//! (gust penetration), and its acceleration.

use super::{add3, norm3, Blimp};
use crate::physics::added_mass::sub;
use crate::physics::dryden::{Dryden, DrydenParams};
use crate::physics::terms::WindForm;
use crate::physics::{PhysicsError, WindConfig};

pub(super) fn mix_seed(a: u64, b: u64) -> u64 {
    // splitmix64 of a combination: nearby seeds give unrelated streams.
    let mut z = a ^ b.rotate_left(32) ^ 0x9E37_79B9_7F4A_7C15;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub(super) fn check_wind(w: &WindConfig) -> Result<(), PhysicsError> {
    if w.mean_mps.iter().any(|x| !x.is_finite()) {
        return Err(PhysicsError::InvalidConfig(format!("wind mean_mps must be finite, got {:?}", w.mean_mps)));
    }
    if w.mean_mps.iter().map(|x| x * x).sum::<f64>().sqrt() > 30.0 {
        return Err(PhysicsError::InvalidConfig(format!(
            "wind mean_mps {:?} is beyond 30 m/s: far outside what the blimp model is meant for",
            w.mean_mps
        )));
    }
    Ok(())
}

impl Blimp {
    /// The filtered gust starts on the raw gust, at rest (the stationary
    /// draw of the Dryden state is the gust the vehicle is already in).
    pub(super) fn start_gust_filter(&mut self) {
        let t = self.data.time_s();
        self.gust_filtered_world = self.gust_world(t);
        self.gust_accel_world = [0.0; 3];
        self.wind_world = add3(self.wind.mean_mps, self.gust_filtered_world);
    }

    /// Gust penetration: the hull averages the gust over its length, a
    /// first-order lag of time constant length / airspeed; the filtered
    /// gust's exact rate drives the gust's inertial force.
    pub(super) fn advance_gust_filter(&mut self, dt_s: f64) {
        let t = self.data.time_s();
        let raw = self.gust_world(t);
        if self.params.terms.wind == WindForm::GazeboNormwind {
            // normwind: one wind vector for the whole vehicle, no inertia.
            self.gust_filtered_world = raw;
            self.gust_accel_world = [0.0; 3];
            self.wind_world = add3(self.wind.mean_mps, raw);
            return;
        }
        let tau = 2.0 * self.params.hull_semi_axes_m[0] / self.penetration_speed_mps();
        let k = 1.0 - (-dt_s / tau).exp();
        for ((filtered, accel), raw) in self.gust_filtered_world.iter_mut().zip(&mut self.gust_accel_world).zip(raw) {
            *filtered += (raw - *filtered) * k;
            *accel = (raw - *filtered) / tau;
        }
        self.wind_world = add3(self.wind.mean_mps, self.gust_filtered_world);
    }

    /// Airspeed that turns the gusts' spatial scales into time, m/s.
    pub(super) fn penetration_speed_mps(&self) -> f64 {
        if let Some(w20) = self.params.fixed_turbulence_w20_mps {
            // normwind converts the spatial scales with W20 itself.
            return w20;
        }
        let qvel = self.data.qvel();
        let air = sub([qvel[0], qvel[1], qvel[2]], self.wind_world);
        norm3(air).max(self.params.dryden_min_airspeed_mps)
    }

    /// MIL-F-8785C's parameters at the current altitude and airspeed.
    pub(super) fn dryden_params_now(&self) -> DrydenParams {
        DrydenParams::low_altitude(
            self.data.qpos()[2],
            self.w20(),
            self.penetration_speed_mps(),
            self.params.dryden_altitude_range_m,
        )
    }

    /// A fresh gust stream (seeded by the wind and reset seeds) with the
    /// parameters of the current state.
    pub(super) fn restart_turbulence(&mut self) {
        let dp = self.dryden_params_now();
        let sample_s = self.params.dryden_sample_s;
        self.dryden = Dryden::new(dp, sample_s, mix_seed(self.wind.seed, self.reset_seed));
        let t = self.data.time_s();
        let g0 = self.dryden.normalized();
        let g1 = self.dryden.step_normalized();
        self.gust_samples = [(t, g0), (t + sample_s, g1)];
    }

    /// The gust at time `t_s` (linear between the fixed-clock samples);
    /// zero when turbulence is off.
    pub(super) fn gust_at(&mut self, t_s: f64) -> [f64; 3] {
        if !self.wind.turbulence {
            return [0.0; 3];
        }
        let sample_s = self.params.dryden_sample_s;
        while t_s > self.gust_samples[1].0 {
            // MIL-F-8785C's scales and intensities follow the altitude, and
            // its time scale the airspeed: retune at every sample.
            let dp = self.dryden_params_now();
            self.dryden.retune(dp);
            let next = self.dryden.step_normalized();
            self.gust_samples = [self.gust_samples[1], (self.gust_samples[1].0 + sample_s, next)];
        }
        let [(t0, g0), (t1, g1)] = self.gust_samples;
        let a = ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let s = self.dryden.params().sigma_mps;
        std::array::from_fn(|i| s[i] * (g0[i] + a * (g1[i] - g0[i])))
    }

    /// MIL-F-8785C's W20 (wind at 20 ft), the turbulence severity: set on
    /// its own, or by default the horizontal mean wind speed (the original's
    /// rule).
    pub(super) fn w20(&self) -> f64 {
        if let Some(w20) = self.params.fixed_turbulence_w20_mps {
            return w20;
        }
        self.wind.turbulence_w20_mps.unwrap_or_else(|| self.wind.mean_mps[0].hypot(self.wind.mean_mps[1]))
    }

    /// Changes the wind. The turbulence intensity follows the new mean; a
    /// new seed restarts the gust stream, the same seed continues it.
    pub fn set_wind(&mut self, wind: WindConfig) -> Result<(), PhysicsError> {
        check_wind(&wind)?;
        let reseed = wind.seed != self.wind.seed;
        self.wind = wind;
        if reseed {
            self.restart_turbulence();
        } else {
            // Same stream: only the intensity changes.
            let dp = self.dryden_params_now();
            self.dryden.set_sigma(dp.sigma_mps);
        }
        self.start_gust_filter();
        Ok(())
    }

    pub fn wind(&self) -> &WindConfig {
        &self.wind
    }

    /// The raw gust at time `t_s` in world axes: u along the horizontal
    /// mean wind (+x when calm), v across it, w up.
    pub(super) fn gust_world(&mut self, t_s: f64) -> [f64; 3] {
        let g = self.gust_at(t_s);
        let m = self.wind.mean_mps;
        let h = m[0].hypot(m[1]);
        let (ux, uy) = if h > 1e-9 { (m[0] / h, m[1] / h) } else { (1.0, 0.0) };
        [g[0] * ux - g[1] * uy, g[0] * uy + g[1] * ux, g[2]]
    }
}
