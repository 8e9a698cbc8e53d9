//! The formulas of the authors' Gazebo plugins as their code computes them,
//! bugs included (../shared/reference/gazebo-vehicle.md, "gv" below, read
//! from robot-perception-group/robust_deep_residual_blimp @ 48f0b0c and
//! checked against airship_simulation's finliftdrag_plugin.cpp): the
//! finliftdrag force of one instance (gv 5.2), the dynamicvolume buoyancy
//! (gv 4), and the net vertical force the authors' test applied at a
//! buoyancy level. Written from the formulas, not from their code.

use std::f64::consts::FRAC_PI_2;

/// One finliftdrag instance's SDF parameters (cp = 0, a0 = 0; cm is forced
/// to 0 by the plugin, so it has no moment terms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftDragCoefficients {
    pub area_m2: f64,
    pub alpha_stall_rad: f64,
    pub cl0: f64,
    /// cl at the stall angle.
    pub cl1: f64,
    /// cl at 90 deg.
    pub cl2: f64,
    pub cw0: f64,
    pub cw1: f64,
    pub cw2: f64,
    /// "radial symmetry": the upward vector comes from the inflow (the hull
    /// points).
    pub radial: bool,
}

impl LiftDragCoefficients {
    /// From the model's `[area, alpha_stall_deg, cl0, cl1, cl2, cw0, cw1,
    /// cw2, radial]`.
    pub fn from_numeric(v: &[f64]) -> Result<Self, String> {
        if v.len() != 9 {
            return Err(format!(
                "needs 9 values (area, alpha_stall_deg, cl0, cl1, cl2, cw0, cw1, cw2, radial), has {}",
                v.len()
            ));
        }
        if v[0].is_nan() || v[0] <= 0.0 {
            return Err(format!("area must be > 0, is {}", v[0]));
        }
        if !(v[1] > 0.0 && v[1] < 90.0) {
            return Err(format!("alpha_stall_deg must be in (0, 90), is {}", v[1]));
        }
        if v[8] != 0.0 && v[8] != 1.0 {
            return Err(format!("radial must be 0 or 1, is {}", v[8]));
        }
        Ok(LiftDragCoefficients {
            area_m2: v[0],
            alpha_stall_rad: v[1].to_radians(),
            cl0: v[2],
            cl1: v[3],
            cl2: v[4],
            cw0: v[5],
            cw1: v[6],
            cw2: v[7],
            radial: v[8] == 1.0,
        })
    }

    /// The slopes the plugin derives (finliftdrag_plugin.cpp's Load).
    fn slopes(&self) -> (f64, f64, f64, f64) {
        let a = self.alpha_stall_rad;
        let post = FRAC_PI_2 - a;
        (
            (self.cl1 - self.cl0) / a,
            (self.cl2 - self.cl1) / post,
            (self.cw1 - self.cw0) / a,
            (self.cw2 - self.cw1) / post,
        )
    }

    /// (cl, cd) at angle of attack `alpha` (in +-90 deg) before the sweep
    /// factor: the plugin's piecewise law, with cd's sign folded by |.|
    /// afterwards (so -stall < alpha < 0 gives |cw0 - cda |alpha||).
    pub fn coefficients(&self, alpha: f64) -> (f64, f64) {
        let (cla, cla_stall, cda, cda_stall) = self.slopes();
        let s = self.alpha_stall_rad;
        let (cl, cd) = if alpha > s {
            ((self.cl0 + cla * s + cla_stall * (alpha - s)).max(0.0), self.cw0 + cda * s + cda_stall * (alpha - s))
        } else if alpha < -s {
            (
                (-(self.cl0 + cla * s) + cla_stall * (alpha + s)).min(0.0),
                -(self.cw0 + cda * s) + cda_stall * (alpha + s),
            )
        } else {
            (self.cl0 + cla * alpha, self.cw0 + cda * alpha)
        };
        (cl, cd)
    }
}

/// ignition::math's Normalize: a vector within 1e-6 of zero length is left
/// as it is.
fn normalize(v: [f64; 3]) -> [f64; 3] {
    let l = dot(v, v).sqrt();
    if l.abs() <= 1e-6 {
        v
    } else {
        [v[0] / l, v[1] / l, v[2] / l]
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// finliftdrag's air-density thinning with the link's world altitude.
pub fn thinned_density(air_density: f64, altitude_m: f64) -> f64 {
    air_density / (1.0 + 0.02 * altitude_m / 304.8)
}

/// What one instance computed: the force (world frame, N) and the angles
/// it used.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LiftDragForce {
    pub force_n: [f64; 3],
    pub alpha_rad: f64,
    /// sin of the sweep angle (span . velocity direction).
    pub sin_sweep: f64,
    /// The dynamic pressure the plugin used, Pa.
    pub q_pa: f64,
}

/// The force of one finliftdrag instance, world frame, exactly as the
/// plugin computes it: `vel_air` is the link origin's velocity relative to
/// the air, `forward`/`upward` the instance's vectors in world axes (unit;
/// `upward` unused when radial), `altitude_m` the link's world z.
///
/// The plugin's bugs reproduced: the in-plane velocity is vel - (vel .
/// span) vel_hat (so it stays parallel to vel and q carries (1 - s)^2), the
/// "cos sweep" factor is 1 - s^2, and the drag below zero alpha is
/// |cw0 - cda |alpha||. One guard: a radial instance in exactly axial flow
/// (|forward x vel_hat| < 1e-6) takes alpha = 0 (its zero-lift drag) where
/// the plugin's unnormalised vectors made it a 90 deg, cw2 drag.
pub fn liftdrag_force(
    c: &LiftDragCoefficients,
    air_density: f64,
    vel_air: [f64; 3],
    forward: [f64; 3],
    upward: [f64; 3],
    altitude_m: f64,
) -> LiftDragForce {
    let none = LiftDragForce { force_n: [0.0; 3], alpha_rad: 0.0, sin_sweep: 0.0, q_pa: 0.0 };
    let speed = dot(vel_air, vel_air).sqrt();
    if speed <= 0.01 {
        return none;
    }
    let vel_i = [vel_air[0] / speed, vel_air[1] / speed, vel_air[2] / speed];
    let rho_alt = thinned_density(air_density, altitude_m);
    let f = forward;
    if c.radial && dot(cross(f, vel_i), cross(f, vel_i)).sqrt() < 1e-6 {
        let q = 0.5 * rho_alt * speed * speed;
        let k = -c.cw0.abs() * q * c.area_m2;
        return LiftDragForce {
            force_n: [k * vel_i[0], k * vel_i[1], k * vel_i[2]],
            alpha_rad: 0.0,
            sin_sweep: 0.0,
            q_pa: q,
        };
    }
    let up = if c.radial { normalize(cross(f, cross(f, vel_i))) } else { upward };
    let span = normalize(cross(f, up));
    let s = dot(span, vel_i).clamp(-1.0, 1.0);
    let cos2 = 1.0 - s * s;
    let along = dot(vel_air, span);
    let v_ld = [vel_air[0] - along * vel_i[0], vel_air[1] - along * vel_i[1], vel_air[2] - along * vel_i[2]];
    let drag_dir = normalize([-v_ld[0], -v_ld[1], -v_ld[2]]);
    let lift_i = normalize(cross(span, v_ld));
    let cos_a = dot(lift_i, up).clamp(-1.0, 1.0);
    let mut alpha = if dot(lift_i, f) >= 0.0 { cos_a.acos() } else { -cos_a.acos() };
    while alpha.abs() > FRAC_PI_2 {
        alpha = if alpha > 0.0 { alpha - std::f64::consts::PI } else { alpha + std::f64::consts::PI };
    }
    let q = 0.5 * rho_alt * dot(v_ld, v_ld);
    let (cl, cd) = c.coefficients(alpha);
    let lift = cl * cos2 * q * c.area_m2;
    let drag = (cd * cos2).abs() * q * c.area_m2;
    let force_n = std::array::from_fn(|i| lift * lift_i[i] + drag * drag_dir[i]);
    LiftDragForce { force_n, alpha_rad: alpha, sin_sweep: s, q_pa: q }
}

/// The dynamicvolume plugin's constants (dynamicvolume_plugin.hpp).
pub mod dynamicvolume {
    pub const GAS_CONSTANT: f64 = 8314.32;
    pub const MOLAR_MASS_AIR: f64 = 28.9644;
    /// The plugin's own g, not the world's.
    pub const G_MPS2: f64 = 9.80665;
    pub const EARTH_RADIUS_M: f64 = 6_356_766.0;
    pub const T0_K: f64 = 288.15;
    pub const LAPSE_K_PER_M: f64 = 0.0065;
    pub const RHO0_KG_M3: f64 = 1.2250;
    pub const PRESSURE_PA: f64 = 97_292.9;
    pub const K_HE: f64 = 3607.95497;
}

/// The dynamicvolume buoyancy, N (world up): at the model pose's altitude
/// `model_z_m` (the plugin reads base_link, the gondola), (rho V - m_He) g.
/// The envelope volume follows the temperature at constant pressure; the
/// density's exponent keeps the plugin's precedence slip (1 + g M / R * L).
pub fn dynamicvolume_lift_n(model_z_m: f64, helium_kg: f64, reference_altitude_m: f64) -> f64 {
    use dynamicvolume::*;
    let h = reference_altitude_m + model_z_m;
    let hgp = EARTH_RADIUS_M * h / (EARTH_RADIUS_M + h);
    let t = T0_K - LAPSE_K_PER_M * hgp;
    let volume = K_HE * t / PRESSURE_PA;
    let rho =
        RHO0_KG_M3 * (t / (t + LAPSE_K_PER_M * hgp)).powf(1.0 + G_MPS2 * MOLAR_MASS_AIR / GAS_CONSTANT * LAPSE_K_PER_M);
    (rho - helium_kg / volume) * volume * G_MPS2
}

/// deflate_blimp.sh's helium mass for buoyancy level `b`, from the masses at
/// b = 0 and b = 1: m_He = m0 + b (m1 - m0).
pub fn helium_mass_kg(law: [f64; 2], b: f64) -> f64 {
    law[0] + b * (law[1] - law[0])
}

/// The authors' test vehicle (gv 2.1, 4, 8): rigid composite mass with the
/// 0.6 kg nose ballast, the world's g, the helium law and the plugin's
/// reference altitude, and the altitude of base_link in the test (100 m).
pub mod authors_test {
    pub const VEHICLE_MASS_KG: f64 = 11.2795;
    pub const WORLD_G_MPS2: f64 = 9.8;
    pub const HELIUM_MASS_KG: [f64; 2] = [10.0, 1.723];
    pub const REFERENCE_ALTITUDE_M: f64 = 341.0;
    pub const MODEL_Z_M: f64 = 100.0;
}

/// The net vertical force (buoyancy minus weight, N, up positive) that the
/// authors' test applied to their vehicle at buoyancy level `b`:
/// -7.30 / -1.61 / +4.07 N at 0.93 / 1.00 / 1.07.
pub fn authors_test_net_force_n(b: f64) -> f64 {
    use authors_test::*;
    dynamicvolume_lift_n(MODEL_Z_M, helium_mass_kg(HELIUM_MASS_KG, b), REFERENCE_ALTITUDE_M)
        - VEHICLE_MASS_KG * WORLD_G_MPS2
}

/// That net force as a fraction of the authors' vehicle's weight (what the
/// paper protocol applies to another plant at level `b`).
pub fn authors_test_net_fraction(b: f64) -> f64 {
    use authors_test::*;
    authors_test_net_force_n(b) / (VEHICLE_MASS_KG * WORLD_G_MPS2)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RHO: f64 = 1.2041;

    fn hull_front() -> LiftDragCoefficients {
        LiftDragCoefficients::from_numeric(&[1.57, 22.0, 0.0, 1.2, 0.0, 0.08, 0.6, 1.2, 1.0]).unwrap()
    }
    fn hull_aft() -> LiftDragCoefficients {
        LiftDragCoefficients { cw0: 0.0, ..hull_front() }
    }
    fn fin() -> LiftDragCoefficients {
        LiftDragCoefficients::from_numeric(&[0.16, 22.0, 0.0, 0.6, 0.0, 0.075, 0.6375, 1.2, 0.0]).unwrap()
    }
    fn flap() -> LiftDragCoefficients {
        LiftDragCoefficients::from_numeric(&[0.16, 22.0, 0.0, 2.0, 0.0, 0.0, 0.6, 1.2, 0.0]).unwrap()
    }

    /// gv 5.1's derived slopes.
    #[test]
    fn slopes_are_the_plugins() {
        let (cla, cla_s, cda, cda_s) = hull_front().slopes();
        assert!((cla - 3.12522).abs() < 1e-5 && (cla_s + 1.01110).abs() < 1e-5, "{cla} {cla_s}");
        assert!((cda - 1.35426).abs() < 1e-5 && (cda_s - 0.50555).abs() < 1e-5, "{cda} {cda_s}");
        let (cla, _, cda, cda_s) = fin().slopes();
        assert!((cla - 1.56261).abs() < 1e-5 && (cda - 1.46495).abs() < 1e-5 && (cda_s - 0.47395).abs() < 1e-5);
        assert!((flap().slopes().0 - 5.20871).abs() < 1e-5);
    }

    /// gv 5.3 at 3 m/s, z 101 m (q = 5.383 Pa): the hull points' normal and
    /// axial force at 10 and 20 deg of crossflow, and the front point's
    /// zero-alpha drag.
    #[test]
    fn hull_points_match_the_reference_numbers() {
        let z = 101.0;
        let q = 0.5 * thinned_density(RHO, z) * 9.0;
        assert!((q - 5.383).abs() < 1e-3, "{q}");
        let x = [1.0, 0.0, 0.0];
        let axial = liftdrag_force(&hull_front(), RHO, [3.0, 0.0, 0.0], x, [0.0; 3], z);
        assert!((axial.force_n[0] + 0.676).abs() < 1e-3 && axial.force_n[2] == 0.0, "{axial:?}");
        for (deg, normal, axial_drag) in [(10.0f64, 9.94, 3.30), (20.0, 20.50, 2.41)] {
            let a = deg.to_radians();
            // The air comes from below the nose-level axis (the hull sinks).
            let v = [3.0 * a.cos(), 0.0, -3.0 * a.sin()];
            let mut f = [0.0; 3];
            for c in [hull_front(), hull_aft()] {
                let r = liftdrag_force(&c, RHO, v, x, [0.0; 3], z);
                assert!((r.alpha_rad - a).abs() < 1e-9 && r.sin_sweep.abs() < 1e-12);
                for (fi, ri) in f.iter_mut().zip(r.force_n) {
                    *fi += ri;
                }
            }
            assert!((f[2] - normal).abs() < 0.01, "{deg}: normal {}", f[2]);
            assert!((-f[0] - axial_drag).abs() < 0.01, "{deg}: axial {}", f[0]);
        }
        // Exactly axial flow: the guarded case is the zero-lift drag.
        let tail_first = liftdrag_force(&hull_front(), RHO, [-3.0, 0.0, 0.0], x, [0.0; 3], z);
        assert!((tail_first.force_n[0] - 0.676).abs() < 1e-3);
    }

    /// The elevator pair at 22 deg gives gv 5.3's 3.44 N of lift; the sweep
    /// bug weakens a vertical surface when the flow comes from its
    /// "upper" span side and boosts it from the other (q (1 -+ s)^2).
    #[test]
    fn flap_lift_and_the_sweep_bug() {
        let z = 101.0;
        let a = 22f64.to_radians();
        let x = [1.0, 0.0, 0.0];
        let up = [0.0, 0.0, 1.0];
        let v = [3.0 * a.cos(), 0.0, -3.0 * a.sin()];
        let r = liftdrag_force(&flap(), RHO, v, x, up, z);
        let lift_dir = [a.sin(), 0.0, a.cos()];
        assert!((2.0 * dot(r.force_n, lift_dir) - 3.44).abs() < 0.01, "{r:?}");
        // A rudder (upward -y, span -z) at 5.7 deg sideslip, rising vs sinking at 0.5 m/s (gv 5.2 item 1).
        let rud_up = [0.0, -1.0, 0.0];
        let b = 0.1f64.atan();
        let q_of = |vz: f64| liftdrag_force(&flap(), RHO, [3.0, 3.0 * b.tan(), vz], x, rud_up, z).q_pa;
        let (rising, sinking) = (q_of(0.5), q_of(-0.5));
        assert!((rising - 7.56).abs() < 0.01 && (sinking - 3.91).abs() < 0.01, "rising {rising} sinking {sinking}");
        let speed2: f64 = 9.0 + 0.09 + 0.25;
        let s = 0.5 / speed2.sqrt();
        assert!((rising - 0.5 * thinned_density(RHO, z) * speed2 * (1.0 + s) * (1.0 + s)).abs() < 1e-9);
    }

    /// Below zero alpha the fixed fins' drag is |cw0 - cda |alpha||: zero near
    /// -2.9 deg, 0.181 at -10 deg against 0.331 at +10 deg (gv 5.2 item 3).
    #[test]
    fn asymmetric_drag_below_zero_alpha() {
        let c = fin();
        let cd = |deg: f64| c.coefficients(f64::to_radians(deg)).1.abs();
        assert!((cd(10.0) - 0.331).abs() < 1e-3 && (cd(-10.0) - 0.181).abs() < 1e-3, "{} {}", cd(10.0), cd(-10.0));
        assert!(cd(-2.93) < 1e-3);
        assert!((cd(40.0) - cd(-40.0)).abs() < 1e-12);
    }

    /// gv 4's table: F_up 103.24 / 108.93 / 114.61 N, net -7.30 / -1.61 /
    /// +4.07 N at b = 0.93 / 1.00 / 1.07.
    #[test]
    fn buoyancy_of_the_authors_test() {
        for (b, up, net) in [(0.93, 103.24, -7.30), (1.0, 108.93, -1.61), (1.07, 114.61, 4.07)] {
            let f = dynamicvolume_lift_n(100.0, helium_mass_kg([10.0, 1.723], b), 341.0);
            assert!((f - up).abs() < 0.01, "{b}: {f}");
            assert!((authors_test_net_force_n(b) - net).abs() < 0.01, "{b}: {}", authors_test_net_force_n(b));
        }
        // The altitude gradient, about -0.0057 N/m.
        let g = dynamicvolume_lift_n(142.0, 1.723, 341.0) - dynamicvolume_lift_n(100.0, 1.723, 341.0);
        assert!((g / 42.0 + 0.0057).abs() < 0.0005, "{}", g / 42.0);
    }

    #[test]
    fn bad_coefficients_are_named() {
        assert!(LiftDragCoefficients::from_numeric(&[1.0; 8]).unwrap_err().contains("9 values"));
        assert!(LiftDragCoefficients::from_numeric(&[0.0, 22.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap_err()
            .contains("area"));
        assert!(LiftDragCoefficients::from_numeric(&[1.0, 22.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5])
            .unwrap_err()
            .contains("radial"));
    }
}
