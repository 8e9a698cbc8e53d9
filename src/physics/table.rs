//! Piecewise-linear aerodynamic coefficient tables over the angle of attack.

use super::PhysicsError;

/// A coefficient as a piecewise-linear function of |angle of attack| on
/// [0, 90] deg, extended to any angle by the flat-plate symmetries: even in
/// the angle, and mirrored about 90 deg for flow from behind.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Breakpoints, radians, strictly increasing, first 0, last pi/2.
    angle_rad: Vec<f64>,
    value: Vec<f64>,
}

impl Table {
    /// From (angle_deg, value) pairs, as the MJCF numeric fields hold them.
    /// `name` labels errors.
    pub fn from_deg_pairs(name: &str, flat: &[f64]) -> Result<Table, PhysicsError> {
        let bad = |why: &str| PhysicsError::InvalidModel(format!("table '{name}': {why}"));
        if flat.len() < 4 || !flat.len().is_multiple_of(2) {
            return Err(bad("needs at least two (angle_deg, value) pairs"));
        }
        if flat.iter().any(|v| !v.is_finite()) {
            return Err(bad("contains a non-finite number"));
        }
        let (angle_deg, value): (Vec<f64>, Vec<f64>) = flat.chunks(2).map(|p| (p[0], p[1])).unzip();
        if angle_deg[0] != 0.0 || *angle_deg.last().unwrap() != 90.0 {
            return Err(bad("angles must run from 0 to 90 deg"));
        }
        if angle_deg.windows(2).any(|w| w[1] <= w[0]) {
            return Err(bad("angles must be strictly increasing"));
        }
        Ok(Table { angle_rad: angle_deg.iter().map(|a| a.to_radians()).collect(), value })
    }

    /// The value at an angle (radians, any real number).
    pub fn eval(&self, angle_rad: f64) -> f64 {
        let a = fold_angle(angle_rad);
        let i = match self.angle_rad.iter().position(|&x| x >= a) {
            Some(0) => return self.value[0],
            Some(i) => i,
            None => return *self.value.last().unwrap(),
        };
        let (x0, x1) = (self.angle_rad[i - 1], self.angle_rad[i]);
        let t = (a - x0) / (x1 - x0);
        self.value[i - 1] + t * (self.value[i] - self.value[i - 1])
    }

    /// Angle of the largest value below 90 deg: the stall angle of a lift table.
    pub fn peak_angle_rad(&self) -> f64 {
        let mut best = 0;
        for i in 0..self.value.len() {
            if self.value[i] > self.value[best] {
                best = i;
            }
        }
        self.angle_rad[best]
    }
}

/// Maps any angle to [0, pi/2]: |a| wrapped to [0, pi], then flow from behind
/// (a > pi/2) mirrored to pi - a.
pub fn fold_angle(angle_rad: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let mut a = angle_rad.abs() % TAU;
    if a > PI {
        a = TAU - a;
    }
    if a > FRAC_PI_2 {
        a = PI - a;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fin_cl() -> Table {
        Table::from_deg_pairs("fin_cl", &[0.0, 0.0, 22.0, 0.6, 90.0, 0.0]).unwrap()
    }

    #[test]
    fn interpolates_between_breakpoints() {
        let t = Table::from_deg_pairs("fin_cd", &[0.0, 0.075, 22.0, 0.6375, 90.0, 1.2]).unwrap();
        assert!((t.eval(0.0) - 0.075).abs() < 1e-15);
        assert!((t.eval(11f64.to_radians()) - (0.075 + 0.6375) / 2.0).abs() < 1e-12);
        assert!((t.eval(22f64.to_radians()) - 0.6375).abs() < 1e-12);
        // 56 deg is half-way from 22 to 90.
        assert!((t.eval(56f64.to_radians()) - (0.6375 + 1.2) / 2.0).abs() < 1e-12);
        assert!((t.eval(90f64.to_radians()) - 1.2).abs() < 1e-12);
    }

    #[test]
    fn lift_stalls_at_22_deg() {
        let t = fin_cl();
        assert!((t.peak_angle_rad() - 22f64.to_radians()).abs() < 1e-12);
        let below = t.eval(21f64.to_radians());
        let at = t.eval(22f64.to_radians());
        let above = t.eval(23f64.to_radians());
        assert!(below < at && above < at, "{below} {at} {above}");
        // The slope changes sign at stall: +0.6/22 per deg before, -0.6/68 after.
        assert!((at - below - 0.6 / 22.0).abs() < 1e-12);
        assert!((at - above - 0.6 / 68.0).abs() < 1e-12);
    }

    #[test]
    fn symmetric_in_angle_and_mirrored_for_reverse_flow() {
        let t = fin_cl();
        for deg in [3.0, 15.0, 22.0, 40.0, 80.0] {
            let a = f64::to_radians(deg);
            let v = t.eval(a);
            assert!((t.eval(-a) - v).abs() < 1e-12);
            assert!((t.eval(std::f64::consts::PI - a) - v).abs() < 1e-12);
            assert!((t.eval(a + std::f64::consts::TAU) - v).abs() < 1e-12);
        }
        assert!(t.eval(std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn rejects_malformed_tables() {
        for bad in [
            vec![0.0, 1.0],
            vec![0.0, 1.0, 90.0],
            vec![5.0, 0.0, 90.0, 1.0],
            vec![0.0, 0.0, 30.0, 1.0, 20.0, 1.0, 90.0, 0.0],
            vec![0.0, 0.0, 90.0, f64::NAN],
        ] {
            let e = Table::from_deg_pairs("t", &bad).unwrap_err().to_string();
            assert!(e.contains("table 't'"), "{e}");
        }
    }
}
