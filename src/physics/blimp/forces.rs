//! The force stage: every plugin force except added mass (buoyancy, hull
//! and appendage drag, fin lift, the gust's inertial force, thrust), mapped
//! to generalised forces in qfrc_applied.

use super::{add3, dot3, Blimp};
use crate::mujoco::Data;
use crate::physics::added_mass::{cross, sub};
use crate::physics::aero::{axial_drag, bluff_drag, crossflow_drag};
use crate::physics::frames::BodyToWorld;
use crate::physics::gazebo::liftdrag_force;
use crate::physics::params::{AeroParams, PartIds};
use crate::physics::terms::WindForm;
use crate::physics::PhysicsError;

impl Blimp {
    /// Every plugin force except added mass, as generalised forces in
    /// qfrc_applied. Mapping them ourselves (the tree is a free hull with
    /// five hinged children) keeps MuJoCo from converting xfrc_applied with
    /// a Jacobian per body in both acceleration passes.
    pub(super) fn apply_forces(&mut self) {
        let d = &self.data;
        let p = &self.params;
        let ids = &self.ids;
        let rho = p.density_kg_m3;
        let hull = ids.hull_body;
        let rot = BodyToWorld::from_matrix(d.xmat(hull));
        let origin = d.xpos(hull);
        let root_com = {
            let s = d.subtree_com_all();
            [s[3 * hull], s[3 * hull + 1], s[3 * hull + 2]]
        };
        let cvel = d.cvel_all();
        let wind = self.wind_world;
        // Velocity relative to the air of a point fixed to `body`.
        let air_velocity = |body: usize, point: [f64; 3]| -> [f64; 3] {
            let c = &cvel[6 * body..6 * body + 6];
            let r = sub(point, root_com);
            let w = cross([c[0], c[1], c[2]], r);
            [c[3] + w[0] - wind[0], c[4] + w[1] - wind[1], c[5] + w[2] - wind[2]]
        };
        // Force and moment about the hull origin, per part: 0 = hull,
        // 1..=4 flaps, 5 stick.
        let mut acc = [[0.0f64; 6]; 6];
        let mut add = |part: usize, point: [f64; 3], f: [f64; 3]| {
            let t = cross(sub(point, origin), f);
            let w = &mut acc[part];
            for i in 0..3 {
                w[i] += f[i];
                w[3 + i] += t[i];
            }
        };

        let centre = d.site_xpos(ids.cb_site);
        // Buoyancy, world up at the envelope centre.
        add(0, centre, [0.0, 0.0, self.lift_n()]);
        match &p.aero {
            AeroParams::Physical(a) => {
                // Axial drag at the envelope centre.
                let v_centre = rot.to_body(air_velocity(hull, centre));
                let fx = axial_drag(rho, a.hull_cd0, p.hull_frontal_area_m2, v_centre[0]);
                add(0, centre, rot.to_world([fx, 0.0, 0.0]));
                // Viscous cross-flow drag acts all along the hull. Aft of the
                // separation point the boundary layer is separated and the
                // potential-flow pressure that the added mass's Munk couple
                // assumes is not recovered, so that part of the couple is
                // taken back there (slender-body distribution of the
                // added-mass lift, (k2 - k1) rho U v_n dA/dx per unit length).
                let [a_m, b_m] = p.hull_semi_axes_m;
                let x_sep = a.hull_separation_x_m;
                let munk = self.solver.added_mass.munk_coefficient_kg_m3();
                for st in p.hull_stations() {
                    let (x, radius, dx) = (st.x_m, st.radius_m, st.dx_m);
                    let pos = add3(centre, rot.to_world([x, 0.0, 0.0]));
                    let v_b = rot.to_body(air_velocity(hull, pos));
                    let mut f_b = crossflow_drag(rho, a.hull_crossflow_cd, 2.0 * radius * dx, v_b);
                    if x < x_sep {
                        let da_dx = -2.0 * std::f64::consts::PI * b_m * b_m * x / (a_m * a_m);
                        let k_pot = -munk * v_b[0] * da_dx * dx;
                        f_b[1] += k_pot * v_b[1];
                        f_b[2] += k_pot * v_b[2];
                    }
                    add(0, pos, rot.to_world(f_b));
                }
                // Appendages: bluff-body drag at their sites.
                for item in &ids.drag_items {
                    let pos = d.site_xpos(item.site);
                    let f = bluff_drag(rho, item.cda_m2, air_velocity(item.body, pos));
                    add(ids.part_of(item.body), pos, f);
                }
                // Fins (on the hull) and flaps (on their own bodies).
                for &s in &ids.fin_sites {
                    let pos = d.site_xpos(s);
                    let rs = BodyToWorld::from_matrix(d.site_xmat(s));
                    let v_local = rs.to_body(air_velocity(hull, pos));
                    add(0, pos, rs.to_world(a.fin.plate_force(rho, v_local)));
                }
                for (i, (&s, &body)) in ids.flap_sites.iter().zip(&ids.flap_bodies).enumerate() {
                    let pos = d.site_xpos(s);
                    let rs = BodyToWorld::from_matrix(d.site_xmat(s));
                    let v_local = rs.to_body(air_velocity(body, pos));
                    add(1 + i, pos, rs.to_world(a.flap.plate_force(rho, v_local)));
                }
            }
            AeroParams::GazeboLiftdrag(families) => {
                // The ten finliftdrag instances: velocity at the link
                // origin, force at the link's centre of mass.
                for (k, item) in ids.liftdrag.iter().enumerate() {
                    let pos = d.site_xpos(item.site);
                    let rs = BodyToWorld::from_matrix(d.site_xmat(item.site));
                    let r = liftdrag_force(
                        &families[item.family],
                        rho,
                        air_velocity(item.body, pos),
                        rs.to_world([1.0, 0.0, 0.0]),
                        rs.to_world([0.0, 0.0, 1.0]),
                        pos[2],
                    );
                    let at = if item.force_at_body_com { d.xipos(item.body) } else { pos };
                    add(ids.part_of(item.body), at, r.force_n);
                    self.liftdrag_out[k] = r;
                }
            }
        }
        if p.terms.wind == WindForm::Dryden {
            // The gust's inertial force: the pressure gradient that
            // accelerates the air (Froude-Krylov, rho V U') and the added
            // mass of the accelerating air (M_A U', body axes), at the
            // centre.
            let ag_b = rot.to_body(self.gust_accel_world);
            let ma = &self.solver.added_mass.diag;
            let m_f = self.displaced_air_kg;
            let f_gust_b = [(m_f + ma[0]) * ag_b[0], (m_f + ma[1]) * ag_b[1], (m_f + ma[2]) * ag_b[2]];
            add(0, centre, rot.to_world(f_gust_b));
        }
        // Thrust along each thruster site's z axis; a main propeller's
        // inflow is the air speed through its disc along the way it pushes.
        let w = self.thrust_speed;
        let mut thrusts = [0.0; 3];
        let mut inflows = [0.0; 2];
        for (k, (&s, part)) in ids.thruster_sites.iter().zip([5, 5, 0]).enumerate() {
            let rs = BodyToWorld::from_matrix(d.site_xmat(s));
            let axis = rs.to_world([0.0, 0.0, 1.0]);
            let pos = d.site_xpos(s);
            let t = if k < 2 {
                let body = if part == 5 { ids.stick_body } else { hull };
                // The propeller moving along its axis through still air
                // sees that much inflow.
                let inflow = w[k].signum() * dot3(air_velocity(body, pos), axis);
                inflows[k] = inflow;
                p.actuators.main_thrust_n(w[k], inflow)
            } else {
                p.actuators.tail_thrust_n(w[k])
            };
            thrusts[k] = t;
            add(part, pos, [t * axis[0], t * axis[1], t * axis[2]]);
        }
        self.thrusts_n = thrusts;
        self.inflow_mps = inflows;

        let (free, hinge) = generalised_forces(&self.data, ids, &acc);
        let dofs = ids.servo_dof;
        let out = self.data.qfrc_applied_mut();
        out.iter_mut().for_each(|x| *x = 0.0);
        out[..6].copy_from_slice(&free);
        for (k, &dof) in dofs.iter().enumerate() {
            out[dof] = hinge[k];
        }
    }

    /// Every plugin force except added mass, for the vehicle put at
    /// velocity `v_world_mps` (envelope centre) and body rates
    /// `omega_body_rad_s` in the current pose: [force world; moment body]
    /// on the free joint. Leaves the blimp at that velocity.
    pub fn plugin_force_at_velocity(
        &mut self,
        v_world_mps: [f64; 3],
        omega_body_rad_s: [f64; 3],
    ) -> Result<[f64; 6], PhysicsError> {
        {
            let qvel = self.data.qvel_mut();
            qvel[..3].copy_from_slice(&v_world_mps);
            qvel[3..6].copy_from_slice(&omega_body_rad_s);
        }
        self.data.forward()?;
        self.apply_forces();
        let q = self.data.qfrc_applied();
        Ok([q[0], q[1], q[2], q[3], q[4], q[5]])
    }
}

/// Generalised forces of per-part world wrenches `acc` ([force; moment
/// about the hull origin]; part 0 = hull, 1..=4 flaps, 5 stick). The free
/// joint takes the total force (its translational velocity is the origin's,
/// in world axes) and the total moment in body axes; each hinge takes its
/// part's moment about its anchor along its axis.
pub(crate) fn generalised_forces(d: &Data, ids: &PartIds, acc: &[[f64; 6]; 6]) -> ([f64; 6], [f64; 5]) {
    let hull = ids.hull_body;
    let rot = BodyToWorld::from_matrix(d.xmat(hull));
    let origin = d.xpos(hull);
    let mut free = [0.0f64; 6];
    let mut hinge = [0.0f64; 5];
    for (part, w) in acc.iter().enumerate() {
        for i in 0..6 {
            free[i] += w[i];
        }
        if part > 0 {
            let j = ids.servo_joints[part - 1];
            let axis = &d.xaxis_all()[3 * j..3 * j + 3];
            let anchor = &d.xanchor_all()[3 * j..3 * j + 3];
            let r = sub([anchor[0], anchor[1], anchor[2]], origin);
            let m = sub([w[3], w[4], w[5]], cross(r, [w[0], w[1], w[2]]));
            hinge[part - 1] = axis[0] * m[0] + axis[1] * m[1] + axis[2] * m[2];
        }
    }
    let m_body = rot.to_body([free[3], free[4], free[5]]);
    free[3..6].copy_from_slice(&m_body);
    (free, hinge)
}
