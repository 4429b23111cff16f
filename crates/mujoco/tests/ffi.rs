//! End-to-end checks of the binding against the installed MuJoCo 2.2.2.
use std::sync::{Arc, Mutex};

use mujoco::{Data, Error, Integrator, JointType, Model, Obj, Warning};

/// One body on a horizontal slide joint, with a motor; RK4, contacts and gravity off.
const SLIDER: &str = r#"<mujoco>
  <option timestep="0.01" integrator="RK4" gravity="0 0 0"><flag contact="disable" energy="enable"/></option>
  <worldbody>
    <body name="cart">
      <joint name="x" type="slide" axis="1 0 0" damping="0.5"/>
      <geom type="sphere" size="0.1" mass="2"/>
    </body>
  </worldbody>
  <actuator><motor name="push" joint="x" gear="1"/></actuator>
</mujoco>"#;

fn slider() -> Model {
    Model::from_xml_str(SLIDER).expect("slider model loads")
}

#[test]
fn version_is_222() {
    assert_eq!(mujoco::version(), 222);
    assert_eq!(mujoco::REQUIRED_VERSION, 222);
    mujoco::check_version().unwrap();
}

#[test]
fn forced_error_is_trapped_and_process_continues() {
    for _ in 0..3 {
        match mujoco::force_error_for_tests() {
            Err(Error::Engine { message }) => assert_eq!(message, "forced error for tests"),
            other => panic!("expected Engine error, got {other:?}"),
        }
    }
    // The engine still works afterwards.
    let m = slider();
    let mut d = Data::new(&m).unwrap();
    d.step().unwrap();
}

/// A real engine error: an mjData stack too small for contact solving. The compiler itself needs
/// some stack (too small fails at load, "Stack overflow"), so use the smallest nstack that loads;
/// a box pushed into the floor then overflows the stack during mj_step.
#[test]
fn stack_overflow_in_step_is_an_engine_error() {
    let xml = |n: usize| {
        format!(
            r#"<mujoco><size nstack="{n}"/><worldbody><geom type="plane" size="5 5 .1"/>
            <body pos="0 0 1"><freejoint/><geom type="box" size=".1 .1 .1" mass="1"/></body>
            </worldbody></mujoco>"#
        )
    };
    match Model::from_xml_str(&xml(1)) {
        Err(Error::Load { message, .. }) => {
            assert!(message.contains("Stack overflow"), "{message}")
        }
        other => panic!("expected a load error, got {other:?}"),
    }
    let (n, m) = (1..4000).find_map(|n| Model::from_xml_str(&xml(n)).ok().map(|m| (n, m))).expect("some nstack loads");
    let mut d = Data::new(&m).unwrap();
    d.qpos_mut()[2] = 0.05; // box centre below its half-size: in contact
    match d.step() {
        Err(Error::Engine { message }) => {
            assert!(message.contains("Stack overflow"), "nstack={n}: {message}")
        }
        other => panic!("nstack={n}: expected Engine error, got {other:?}"),
    }
    // The same Data is usable again once out of contact (the wrapper released the stack).
    d.reset().unwrap();
    d.step().unwrap();
    assert!(d.time() > 0.0);
}

#[test]
fn huge_force_is_a_reported_blow_up_not_a_silent_reset() {
    let m = slider();
    let mut d = Data::new(&m).unwrap();
    for _ in 0..5 {
        d.step().unwrap();
    }
    for round in 1..=2 {
        let t0 = d.time();
        assert!(t0 > 0.0);
        d.qfrc_applied_mut()[0] = 1e30;
        match d.step() {
            Err(Error::Warning { kind, time, info, message }) => {
                assert_eq!(kind, Warning::BadQacc);
                assert_eq!(time, t0, "time must be the time before the step");
                assert_eq!(info, 0, "dof index");
                assert!(message.contains("QACC"), "{message}");
            }
            other => panic!("round {round}: expected BadQacc, got {other:?}"),
        }
        // MuJoCo did reset the state; a plain count comparison would miss round 2.
        assert!(d.time() < t0);
        assert_eq!(d.warning_counts()[Warning::BadQacc.index()], round);
        for _ in 0..5 {
            d.step().unwrap();
        }
    }
    d.reset().unwrap();
    assert_eq!(d.warning_counts(), [0; Warning::COUNT]);
}

/// Runs one RK4 step with a callback installed by `install`, returns the recorded stage times.
fn stage_times(install: fn(&mut Data, Arc<Mutex<Vec<f64>>>)) -> (f64, f64, Vec<f64>) {
    let m = slider();
    assert_eq!(m.integrator(), Integrator::RK4);
    let mut d = Data::new(&m).unwrap();
    d.set_time(1.0);
    d.step().unwrap(); // also checks that no callback is called before one is set
    let times = Arc::new(Mutex::new(Vec::new()));
    install(&mut d, times.clone());
    let t = d.time();
    d.step().unwrap();
    let got = times.lock().unwrap().clone();
    (t, m.timestep(), got)
}

fn assert_rk4_stages(t: f64, h: f64, got: &[f64]) {
    let want = [t, t + h / 2.0, t + h / 2.0, t + h];
    assert_eq!(got.len(), 4, "callback calls per RK4 step: {got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "stage times {got:?}, want {want:?}");
    }
}

#[test]
fn rk4_calls_control_four_times_at_stage_times() {
    let (t, h, got) = stage_times(|d, times| {
        d.set_control(Box::new(move |hook| {
            times.lock().unwrap().push(hook.time());
            hook.ctrl_mut()[0] = 1.0;
        }))
    });
    assert_rk4_stages(t, h, &got);
}

#[test]
fn rk4_calls_passive_four_times_at_stage_times() {
    let (t, h, got) = stage_times(|d, times| {
        d.set_passive(Box::new(move |hook| {
            times.lock().unwrap().push(hook.time());
            hook.qfrc_passive_mut()[0] += 1.0;
        }))
    });
    assert_rk4_stages(t, h, &got);
}

/// A passive force F = -k x from the callback matches MuJoCo's own joint stiffness.
#[test]
fn passive_callback_force_is_applied() {
    let mut m1 = slider();
    m1.jnt_stiffness_mut()[0] = 3.0;
    m1.dof_damping_mut()[0] = 0.0;
    let mut m2 = m1.clone();
    m2.jnt_stiffness_mut()[0] = 0.0;
    let (mut d1, mut d2) = (Data::new(&m1).unwrap(), Data::new(&m2).unwrap());
    d1.qpos_mut()[0] = 0.3;
    d2.qpos_mut()[0] = 0.3;
    d2.set_passive(Box::new(|hook| {
        let x = hook.qpos()[0];
        let v = hook.object_velocity(1, false);
        assert!((v[3] - hook.qvel()[0]).abs() < 1e-12); // linear x velocity of the cart
        hook.qfrc_passive_mut()[0] -= 3.0 * x;
    }));
    for _ in 0..100 {
        d1.step().unwrap();
        d2.step().unwrap();
    }
    assert!((d1.qpos()[0] - d2.qpos()[0]).abs() < 1e-12, "{} vs {}", d1.qpos()[0], d2.qpos()[0]);
    assert!(d1.qpos()[0] != 0.3);
}

/// Callbacks belong to one Data: another Data stepping on the same thread does not run them.
#[test]
fn callbacks_dispatch_only_to_their_data() {
    let m = slider();
    let calls = Arc::new(Mutex::new(0));
    let mut a = Data::new(&m).unwrap();
    let c = calls.clone();
    a.set_control(Box::new(move |_| *c.lock().unwrap() += 1));
    let mut b = Data::new(&m).unwrap();
    b.step().unwrap();
    assert_eq!(*calls.lock().unwrap(), 0);
    a.step().unwrap();
    assert_eq!(*calls.lock().unwrap(), 4);
    // After a's step the thread-local dispatch pointer is cleared: a raw MuJoCo call (which runs
    // the global trampolines) reaches no closure.
    unsafe { mujoco::sys::mj_forward(m.as_ptr(), b.as_mut_ptr()) };
    assert_eq!(*calls.lock().unwrap(), 4);
    b.step().unwrap();
    a.clear_callbacks();
    a.step().unwrap();
    assert_eq!(*calls.lock().unwrap(), 4);
}

#[test]
fn panicking_callback_is_an_error_not_an_abort() {
    let m = slider();
    let mut d = Data::new(&m).unwrap();
    d.set_control(Box::new(|hook| {
        if hook.time() > 0.0 {
            panic!("boom at {}", hook.time());
        }
    }));
    match d.step() {
        Err(Error::Callback { message }) => assert!(message.starts_with("boom at "), "{message}"),
        other => panic!("expected Callback error, got {other:?}"),
    }
    d.clear_callbacks();
    d.step().unwrap();
}

#[test]
fn malformed_xml_reports_mujoco_parser_message() {
    match Model::from_xml_str("<mujoco><worldbody><body></mujoco>") {
        Err(Error::Load { message, .. }) => {
            assert!(message.contains("XML_ERROR_MISMATCHED_ELEMENT"), "{message}");
            assert!(message.contains("Line number=1"), "{message}");
        }
        other => panic!("expected Load error, got {other:?}"),
    }
}

#[test]
fn unknown_attribute_is_rejected_with_element_and_line() {
    let xml = "<mujoco>\n<worldbody>\n<body>\n<geom size=\"1\" bogus=\"2\"/>\n</body>\n</worldbody>\n</mujoco>";
    match Model::from_xml_str(xml) {
        Err(Error::Load { message, .. }) => {
            assert!(message.contains("unrecognized attribute: 'bogus'"), "{message}");
            assert!(message.contains("Element 'geom', line 4"), "{message}");
        }
        other => panic!("expected Load error, got {other:?}"),
    }
}

#[test]
fn missing_file_is_a_load_error_naming_the_path() {
    let p = std::env::temp_dir().join("xval-definitely-missing-model.xml");
    let e = Model::from_xml_file(&p).unwrap_err();
    match &e {
        Error::Load { path, message } => {
            assert_eq!(path, &p);
            assert!(message.contains("No such file"), "{message}");
        }
        other => panic!("expected Load error, got {other:?}"),
    }
    assert!(e.to_string().contains(&*p.to_string_lossy()), "{e}");
}

#[test]
fn from_xml_file_loads_and_names_resolve() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("slider.xml");
    std::fs::write(&p, SLIDER).unwrap();
    let m = Model::from_xml_file(&p).unwrap();
    assert_eq!((m.nq(), m.nv(), m.nu(), m.nbody(), m.njnt(), m.neq()), (1, 1, 1, 2, 1, 0));
    assert_eq!(m.body_id("cart"), Some(1));
    assert_eq!(m.body_name(1), "cart");
    assert_eq!(m.body_name(0), "world");
    assert_eq!(m.joint_id("x"), Some(0));
    assert_eq!(m.actuator_id("push"), Some(0));
    assert_eq!(m.actuator_name(0), "push");
    assert_eq!(m.body_id("nope"), None);
    assert_eq!(m.require(Obj::Joint, "y"), Err(Error::NotFound { kind: "joint", name: "y".into() }));
    assert_eq!(m.jnt_type(0), JointType::Slide);
    assert_eq!(m.jnt_axis(0), [1.0, 0.0, 0.0]);
    assert_eq!((m.jnt_qposadr(0), m.jnt_dofadr(0), m.jnt_bodyid(0)), (0, 0, 1));
    assert_eq!(m.body_mass()[1], 2.0);
    assert_eq!(m.dof_damping(), &[0.5]);
    assert_eq!(m.actuator_gear()[0][0], 1.0);
    assert!(m.energy_enabled());
    assert!(m.contact_disabled());
    assert_eq!(m.gravity(), [0.0; 3]);
    assert_eq!(m.timestep(), 0.01);
}

#[test]
fn set_state_checks_lengths() {
    let m = slider();
    let mut d = Data::new(&m).unwrap();
    assert_eq!(d.set_state(&[0.0, 1.0], &[0.0]), Err(Error::Size { what: "qpos", expected: 1, got: 2 }));
    assert_eq!(d.set_state(&[0.0], &[]), Err(Error::Size { what: "qvel", expected: 1, got: 0 }));
    assert_eq!(d.qpos(), &[0.0]);
    d.set_state(&[0.25], &[-1.0]).unwrap();
    assert_eq!((d.qpos(), d.qvel()), (&[0.25][..], &[-1.0][..]));
}

/// Editing a mass needs set_const; the force/acceleration relation then follows the new mass.
#[test]
fn mass_edit_with_set_const_changes_dynamics() {
    let mut m = slider();
    m.body_mass_mut()[1] = 4.0;
    m.dof_damping_mut()[0] = 0.0;
    m.set_const().unwrap();
    let mut d = Data::new(&m).unwrap();
    d.ctrl_mut()[0] = 2.0;
    d.forward().unwrap();
    assert!((d.qacc()[0] - 0.5).abs() < 1e-9, "qacc {}", d.qacc()[0]);
    // Potential is 0 here (no gravity, no springs); kinetic after setting a velocity.
    d.qvel_mut()[0] = 1.0;
    d.forward().unwrap();
    assert!((d.energy()[1] - 2.0).abs() < 1e-9, "energy {:?}", d.energy());
}

/// A free slider with a force input under RK4: x+ = x + h v + h^2/(2m) u, v+ = v + h u / m.
#[test]
fn transition_fd_matches_double_integrator() {
    let mut m = slider();
    m.dof_damping_mut()[0] = 0.0;
    let mut d = Data::new(&m).unwrap();
    let (a, b) = d.transition_fd(1e-6, true).unwrap();
    let (h, mass) = (m.timestep(), 2.0);
    let want_a = [1.0, h, 0.0, 1.0];
    let want_b = [h * h / (2.0 * mass), h / mass];
    for (g, w) in a.iter().zip(want_a) {
        assert!((g - w).abs() < 1e-6, "A = {a:?}, want {want_a:?}");
    }
    for (g, w) in b.iter().zip(want_b) {
        assert!((g - w).abs() < 1e-6, "B = {b:?}, want {want_b:?}");
    }
    assert_eq!(d.time(), 0.0, "state restored");
}

/// Several threads step their own Data on one shared Model; each sees only its own callback.
#[test]
fn threads_share_a_model_and_keep_their_own_callbacks() {
    let m = slider();
    std::thread::scope(|s| {
        for k in 0..4 {
            let m = &m;
            s.spawn(move || {
                let calls = Arc::new(Mutex::new(0usize));
                let c = calls.clone();
                let mut d = Data::new(m).unwrap();
                d.set_control(Box::new(move |hook| {
                    *c.lock().unwrap() += 1;
                    hook.ctrl_mut()[0] = k as f64;
                }));
                for _ in 0..200 {
                    d.step().unwrap();
                }
                assert_eq!(*calls.lock().unwrap(), 800);
                assert_eq!(d.ctrl(), &[k as f64]);
            });
        }
    });
}

/// `mj_fullM`, `mj_jac` and `qfrc_bias` on the slider: M = [2], the point's Jacobian is the slide
/// axis, the bias is zero without gravity or velocity-dependent forces; wrong sizes and bodies
/// are errors, never out-of-bounds reads.
#[test]
fn full_inertia_jacobian_and_bias() {
    let m = slider();
    let mut d = Data::new(&m).unwrap();
    d.forward().unwrap();
    let mut full = [0.0; 1];
    d.full_inertia(&mut full).unwrap();
    assert!((full[0] - 2.0).abs() < 1e-12, "{full:?}");
    assert!(matches!(d.full_inertia(&mut [0.0; 2]), Err(Error::Size { .. })));
    let cart = m.body_id("cart").unwrap();
    let (mut jp, mut jr) = ([0.0; 3], [0.0; 3]);
    d.jac_point(cart, [0.3, 0.0, 0.2], &mut jp, &mut jr).unwrap();
    assert_eq!((jp, jr), ([1.0, 0.0, 0.0], [0.0; 3]));
    assert!(matches!(d.jac_point(99, [0.0; 3], &mut jp, &mut jr), Err(Error::NotFound { .. })));
    assert!(matches!(d.jac_point(cart, [0.0; 3], &mut [0.0; 2], &mut jr), Err(Error::Size { .. })));
    assert_eq!(d.qfrc_bias(), &[0.0]);
    assert_eq!(m.body_iquat()[cart].len(), 4);
}

/// `step_n` is n plain steps with the callbacks active: bit-identical to n guarded steps, the
/// control callback runs at all 4 n RK4 stages, and an engine error still comes back as Err.
#[test]
fn step_n_is_n_steps_with_callbacks() {
    let m = slider();
    let calls = Arc::new(Mutex::new(0usize));
    let (mut a, mut b) = (Data::new(&m).unwrap(), Data::new(&m).unwrap());
    let c = calls.clone();
    a.set_control(Box::new(move |hook| {
        *c.lock().unwrap() += 1;
        hook.ctrl_mut()[0] = hook.time().sin();
    }));
    b.set_control(Box::new(|hook| hook.ctrl_mut()[0] = hook.time().sin()));
    a.step_n(25).unwrap();
    for _ in 0..25 {
        b.step().unwrap();
    }
    assert_eq!(*calls.lock().unwrap(), 100);
    assert_eq!(a.qpos()[0].to_bits(), b.qpos()[0].to_bits());
    assert_eq!(a.qvel()[0].to_bits(), b.qvel()[0].to_bits());
    assert!(a.qpos()[0] != 0.0);
    let mut huge = Data::new(&m).unwrap();
    huge.set_control(Box::new(|hook| hook.ctrl_mut()[0] = 1e300));
    assert!(huge.step_n(10).is_err(), "a blow-up inside the loop is reported");
}
