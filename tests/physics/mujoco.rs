//! The safe MuJoCo wrapper: loading errors, threads, divergence reporting.

use blimpsim::mujoco::{Data, MjError, Model, ObjType};
use std::sync::Arc;

const PENDULUM: &str = r#"
<mujoco model="pendulum">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <custom><numeric name="coef" data="1.5 2.5"/></custom>
  <worldbody>
    <body name="link" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.05"/>
      <geom type="sphere" pos="0.3 0 -0.6" size="0.05" mass="1"/>
      <site name="tip" pos="0.3 0 -0.6"/>
    </body>
  </worldbody>
  <actuator><motor name="torque" joint="hinge" ctrlrange="-1 1"/></actuator>
</mujoco>"#;

fn pendulum() -> Arc<Model> {
    Arc::new(Model::from_xml_str(PENDULUM, "pendulum").expect("pendulum compiles"))
}

fn write_temp(name: &str, text: &str) -> std::path::PathBuf {
    let p = crate::common::tmp_in("blimpsim-mujoco", name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn version_is_2_2_2() {
    assert_eq!(blimpsim::mujoco::version(), 222);
    assert_eq!(blimpsim::mujoco::version_string(), "2.2.2");
}

#[test]
fn named_lookups_and_custom_numeric() {
    let m = pendulum();
    assert_eq!(m.nq(), 1);
    assert_eq!(m.nu(), 1);
    assert_eq!(m.id(ObjType::Body, "link").unwrap(), 1);
    assert_eq!(m.id(ObjType::Joint, "hinge").unwrap(), 0);
    assert_eq!(m.id(ObjType::Actuator, "torque").unwrap(), 0);
    assert_eq!(m.id(ObjType::Site, "tip").unwrap(), 0);
    assert_eq!(m.numeric("coef").unwrap(), &[1.5, 2.5]);
    match m.id(ObjType::Body, "nothing") {
        Err(MjError::UnknownName { kind, name }) => {
            assert_eq!(kind, "body");
            assert_eq!(name, "nothing");
        }
        other => panic!("expected UnknownName, got {other:?}"),
    }
    assert!((m.total_mass_kg() - 1.0).abs() < 1e-12);
}

#[test]
fn malformed_xml_names_file_and_line() {
    let p = write_temp("broken.xml", "<mujoco><worldbody><body></worldbody></mujoco>");
    let err = Model::from_xml_path(&p).unwrap_err().to_string();
    assert!(err.contains("broken.xml"), "{err}");
    assert!(err.to_lowercase().contains("xml") || err.contains("line"), "{err}");
}

#[test]
fn bad_attribute_value_is_reported() {
    let p = write_temp("badattr.xml", r#"<mujoco><worldbody><geom type="sphere" size="abc"/></worldbody></mujoco>"#);
    let err = Model::from_xml_path(&p).unwrap_err().to_string();
    assert!(err.contains("badattr.xml"), "{err}");
    assert!(err.contains("size") || err.contains("number"), "{err}");
}

#[test]
fn missing_file_is_reported() {
    let err = Model::from_xml_path("/nonexistent/model.xml").unwrap_err().to_string();
    assert!(err.contains("/nonexistent/model.xml") && err.contains("not found"), "{err}");
}

#[test]
fn unknown_element_in_string_model_is_reported() {
    let err = Model::from_xml_str("<mujoco><bogus/></mujoco>", "inline-test").unwrap_err().to_string();
    assert!(err.contains("inline-test") && err.contains("bogus"), "{err}");
}

fn swing(model: Arc<Model>, torque: f64, steps: usize) -> Vec<f64> {
    let mut d = Data::new(model).unwrap();
    d.qpos_mut()[0] = 0.3;
    let mut trace = Vec::with_capacity(steps);
    for _ in 0..steps {
        d.ctrl_mut()[0] = torque;
        d.step().unwrap();
        trace.push(d.qpos()[0]);
    }
    trace
}

#[test]
fn two_threads_match_sequential_runs() {
    let m = pendulum();
    let seq_a = swing(Arc::clone(&m), 0.2, 5000);
    let seq_b = swing(Arc::clone(&m), -0.4, 5000);
    let (ma, mb) = (Arc::clone(&m), Arc::clone(&m));
    let ta = std::thread::spawn(move || swing(ma, 0.2, 5000));
    let tb = std::thread::spawn(move || swing(mb, -0.4, 5000));
    let (par_a, par_b) = (ta.join().unwrap(), tb.join().unwrap());
    assert_eq!(seq_a, par_a);
    assert_eq!(seq_b, par_b);
    assert_ne!(seq_a, seq_b, "different torques must give different motion");
}

#[test]
fn nan_state_is_reported_as_divergence() {
    let m = pendulum();
    let mut d = Data::new(m).unwrap();
    d.step().unwrap();
    d.qvel_mut()[0] = f64::NAN;
    match d.step() {
        Err(MjError::Diverged { warning, .. }) => {
            assert!(warning.contains("qvel") || warning.contains("qacc"), "{warning}")
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    // MuJoCo reset the state; after our reset stepping works again.
    d.reset();
    d.step().unwrap();
    assert!(d.qpos()[0].is_finite());
}

#[test]
fn split_step_equals_full_step() {
    let m = pendulum();
    let mut a = Data::new(Arc::clone(&m)).unwrap();
    let mut b = Data::new(m).unwrap();
    a.qpos_mut()[0] = 0.7;
    b.qpos_mut()[0] = 0.7;
    for _ in 0..200 {
        a.step().unwrap();
        b.step1().unwrap();
        b.step2().unwrap();
    }
    assert_eq!(a.qpos(), b.qpos());
    assert_eq!(a.qvel(), b.qvel());
}

#[test]
fn mass_matrix_of_pendulum_matches_parallel_axis_inertia() {
    // Solid sphere of mass m, radius r at distance L from the hinge:
    // I = m (L^2 + 2 r^2 / 5) (parallel-axis theorem).
    let m = pendulum();
    let mut d = Data::new(m).unwrap();
    d.forward().unwrap();
    let length = (0.3f64.powi(2) + 0.6f64.powi(2)).sqrt();
    let expected = length * length + 0.4 * 0.05 * 0.05;
    let got = d.full_mass_matrix()[0];
    assert!((got - expected).abs() < 1e-9, "I = {got}, expected {expected}");
}

#[test]
fn out_of_range_body_ids_panic_before_reaching_mujoco() {
    let m = pendulum();
    let nbody = m.nbody();
    let mut d = Data::new(m).unwrap();
    d.forward().unwrap();
    // In range: the pendulum link works through all three calls.
    let (jacp, _) = d.jacobian([0.3, 0.0, 0.4], 1);
    assert!(jacp.iter().any(|v| *v != 0.0));
    let bad = nbody + 5;
    let panics = |f: &mut dyn FnMut()| {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let msg = r.expect_err("a bad id must panic");
        msg.downcast_ref::<String>().cloned().unwrap_or_default()
    };
    let a = panics(&mut || drop(d.jacobian([0.0; 3], bad)));
    let b = panics(&mut || {
        let _ = d.body_velocity(bad, true);
    });
    let c = panics(&mut || d.apply_force_at([1.0; 3], [0.0; 3], [0.0; 3], bad));
    for (what, msg) in [("jacobian", a), ("body_velocity", b), ("apply_force_at", c)] {
        assert!(msg.contains(what) && msg.contains("out of range"), "{msg}");
    }
    // The Data is untouched and still usable.
    assert!(d.qfrc_applied().iter().all(|v| *v == 0.0));
    d.step().unwrap();
}

#[test]
fn out_of_range_names_are_none() {
    let m = pendulum();
    assert_eq!(m.name(ObjType::Body, 1).as_deref(), Some("link"));
    assert_eq!(m.name(ObjType::Body, 99), None);
    assert_eq!(m.name(ObjType::Site, 1), None);
}

/// Two boxes resting on a plane: the contacts need more solver stack than the
/// compiler's own checks, so `nstack` can be set to load but overflow in step.
fn stacked_boxes(nstack: usize) -> String {
    format!(
        r#"<mujoco><size nstack="{nstack}"/><worldbody>
      <geom type="plane" size="5 5 0.1"/>
      <body pos="0 0 0.05"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
      <body pos="0.1 0 0.3"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
    </worldbody></mujoco>"#
    )
}

#[test]
fn stack_overflow_while_compiling_is_a_load_error() {
    // MuJoCo's compiler catches its own engine errors: no abort here.
    let err = Model::from_xml_str(&stacked_boxes(300), "tiny-stack").unwrap_err();
    assert!(matches!(err, MjError::Load { .. }), "{err:?}");
    assert!(err.to_string().contains("Stack overflow"), "{err}");
}

/// An engine error in a step (`mju_error`: here the solver's stack
/// overflowing once the boxes touch) comes back as an error naming the
/// cause and the fix, with the state reset, instead of ending the process
/// (MuJoCo's default handler calls `exit`).
#[test]
fn engine_error_in_a_step_is_an_error_and_the_data_stays_usable() {
    let m = Arc::new(Model::from_xml_str(&stacked_boxes(700), "tiny-stack").expect("loads"));
    let mut d = Data::new(m).unwrap();
    let mut fault = None;
    for k in 0..200 {
        match d.step() {
            Ok(()) => {}
            Err(e) => {
                fault = Some((k, e));
                break;
            }
        }
    }
    let (k, e) = fault.expect("the contacts overflow a 700-word stack within 200 steps");
    assert!(k > 0, "the first steps, before contact, fit the stack");
    assert!(matches!(e, MjError::EngineFault { .. }), "{e:?}");
    let text = e.to_string();
    assert!(text.contains("Stack overflow") || text.contains("stack"), "{text}");
    assert!(text.contains("nstack"), "the message suggests the fix: {text}");
    assert_eq!(d.time_s(), 0.0, "the data was reset");
    // The reset data steps again as the fresh one did: the same steps fit.
    for _ in 0..k {
        d.step().expect("the steps before contact fit the stack after the reset");
    }
}

/// Several threads fail independently: each thread's guard catches its own
/// engine's error.
#[test]
fn engine_errors_on_worker_threads_come_back_to_each_thread() {
    let m = Arc::new(Model::from_xml_str(&stacked_boxes(700), "tiny-stack").expect("loads"));
    let handles: Vec<_> = (0..3)
        .map(|_| {
            let m = m.clone();
            std::thread::spawn(move || {
                let mut d = Data::new(m).unwrap();
                (0..200).find_map(|_| d.step().err()).map(|e| matches!(e, MjError::EngineFault { .. }))
            })
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), Some(true));
    }
}
