//! Numbers behind lab 5's tolerances (both systems' TOML headers): the printed linear models and
//! the penalty model integrated in Rust (RK4 at a fine step, no MuJoCo), against the project's
//! exact models. `cargo test --release -p xval-systems lab5_derivation -- --ignored --nocapture`
//! prints one `RUN` line per run, from which `lab5_toml_gen.py` writes both TOML files (their tolerances and `why`s).

use crate::lab5_common::{
    axle_velocity, lagrange_acc,
    tests::{code, handout},
    Params,
};
use crate::lab5_trailer_noslip::damper;
use xval::System;

type Rhs<'a> = dyn Fn(&[f64], &mut [f64]) + 'a;

/// One step of the harness's RK4 on an autonomous right-hand side.
fn rk4(f: &Rhs, x: &mut [f64], h: f64) {
    let step = |_: f64, y: &[f64], d: &mut [f64]| -> Result<(), ()> {
        f(y, d);
        Ok(())
    };
    xval::sim::integrate::rk4_step(step, 0.0, h, x, &mut vec![0.0; x.len()]).unwrap();
}

/// Output points every `dt` of an RK4 run at `h`.
fn traj(f: &Rhs, x0: &[f64], t_end: f64, h: f64, dt: f64) -> Vec<Vec<f64>> {
    let mut x = x0.to_vec();
    let per = (dt / h).round() as usize;
    let n = (t_end / dt).round() as usize;
    let mut out = vec![x.clone()];
    for _ in 0..n {
        for _ in 0..per {
            rk4(f, &mut x, h);
        }
        out.push(x.clone());
    }
    out
}

fn ranges(t: &[Vec<f64>]) -> Vec<(f64, f64)> {
    (0..t[0].len()).map(|i| t.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x[i]), b.max(x[i])))).collect()
}

/// Largest |a - b| over the run relative to the range of b, per component.
fn gap(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<f64> {
    let r = ranges(b);
    (0..b[0].len()).map(|i| a.iter().zip(b).map(|(x, y)| (x[i] - y[i]).abs()).fold(0.0, f64::max) / (r[i].1 - r[i].0)).collect()
}

fn stage_rhs<'a, S: System<Params = Params>>(sys: &S, name: &str, p: &'a Params, n: usize) -> Box<dyn xval::model::forms::StageFn + 'a> {
    sys.stages().into_iter().find(|s| s.name == name).unwrap().form.bind(p, n, &[])
}

fn grid(box_: &[(f64, f64)], per: usize) -> Vec<Vec<f64>> {
    let n = box_.len();
    let total = per.pow(n as u32);
    (0..total)
        .map(|mut k| {
            (0..n)
                .map(|i| {
                    let j = k % per;
                    k /= per;
                    box_[i].0 + (box_[i].1 - box_[i].0) * j as f64 / (per - 1) as f64
                })
                .collect()
        })
        .collect()
}

fn widen(r: &[(f64, f64)]) -> Vec<(f64, f64)> {
    r.iter()
        .map(|(a, b)| {
            let s = (b - a).max(1e-6);
            (a - 0.1 * s, b + 0.1 * s)
        })
        .collect()
}

/// The penalty model in engine coordinates z = (y, th, y', r).
fn penalty_rhs(p: &Params) -> impl Fn(&[f64], &mut [f64]) + '_ {
    move |z: &[f64], dz: &mut [f64]| {
        let d = p.data();
        let (v_lat, _) = axle_velocity(&d, z[1], z[2], z[3]);
        let ft = -damper(p, &d) * v_lat;
        let (ydd, rd) = lagrange_acc(&d, z[0], z[1], z[3], ft);
        dz[0] = z[2];
        dz[1] = z[3];
        dz[2] = ydd;
        dz[3] = rd;
    }
}

fn on_constraint(p: &Params, x: &[f64]) -> Vec<f64> {
    let d = p.data();
    let (r, th, ds) = (x[0], x[1], x[2]);
    vec![-ds, th, (d.u * th.sin() + d.l * r) / th.cos(), r]
}

fn jacobian(f: &Rhs, n: usize) -> Vec<f64> {
    let eps = 1e-7;
    let mut j = vec![0.0; n * n];
    for k in 0..n {
        let (mut xp, mut xm) = (vec![0.0; n], vec![0.0; n]);
        xp[k] = eps;
        xm[k] = -eps;
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        f(&xp, &mut a);
        f(&xm, &mut b);
        for i in 0..n {
            j[i * n + k] = (a[i] - b[i]) / (2.0 * eps);
        }
    }
    j
}

fn fmt(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.4e}")).collect::<Vec<_>>().join(",")
}

fn fmt_box(b: &[(f64, f64)]) -> String {
    b.iter().map(|(a, c)| format!("{a:.5e}:{c:.5e}")).collect::<Vec<_>>().join(",")
}

pub fn runs() -> Vec<(&'static str, Params, [f64; 4], f64, f64)> {
    let th2 = 2.0f64.to_radians();
    let mut v = vec![];
    // (name, params, slip x0 (V, r, th, ds), slip T, no-slip T)
    for (g, ts, tn) in [(0.8, 10.0, 10.0), (0.9, 10.0, 10.0), (1.0, 10.0, 10.0), (1.1, 10.0, 4.9), (1.2, 10.0, 2.6), (1.3, 7.0, 1.9)] {
        let name: &'static str = Box::leak(format!("code_g{:03}", (g * 100.0f64).round() as i32).into_boxed_str());
        v.push((name, code(g), [0.0, 0.0, th2, 0.0], ts, tn));
    }
    for (g, ts, tn) in [(0.8, 20.0, 20.0), (0.9, 20.0, 20.0), (1.0, 20.0, 20.0), (1.1, 20.0, 6.3), (1.2, 20.0, 3.3), (1.3, 20.0, 2.3)] {
        let name: &'static str = Box::leak(format!("handout_g{:03}", (g * 100.0f64).round() as i32).into_boxed_str());
        v.push((name, handout(g), [0.0, 0.0, th2, 0.0], ts, tn));
    }
    v.push(("run_a", handout(0.9), [0.05, 0.03, 0.06, 0.004], 8.0, 8.0));
    v.push(("run_b", code(1.15), [-0.2, 0.1, 0.15, -0.015], 6.0, 6.0));
    v
}

#[test]
#[ignore]
fn lab5_derivation_runs() {
    let h = 2.5e-4;
    let dt = 0.01;
    let all = runs();
    let lines: Vec<String> = std::thread::scope(|sc| {
        let hs: Vec<_> = all.iter().map(|(name, p, x0, ts, tn)| sc.spawn(move || {
            let mut out = String::new();
            // Slip.
            let sys = &crate::lab5_trailer::SYSTEM;
            let proj = stage_rhs(sys, "project", p, 4);
            let lin = stage_rhs(sys, "state_slip", p, 4);
            let fp = |x: &[f64], dx: &mut [f64]| proj.eval(0.0, x, &[], dx).unwrap();
            let fl = |x: &[f64], dx: &mut [f64]| lin.eval(0.0, x, &[], dx).unwrap();
            let tp = traj(&fp, x0, *ts, h, dt);
            let tl = traj(&fl, x0, *ts, h, dt);
            let bx = widen(&ranges(&tp));
            let mut l1 = vec![0.0; 4];
            for x in grid(&bx, 7) {
                let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
                fp(&x, &mut a);
                fl(&x, &mut b);
                for i in 0..4 {
                    l1[i] = f64::max(l1[i], (a[i] - b[i]).abs());
                }
            }
            let mut extra = String::new();
            for st in ["coupled", "coupled.small_th", "coupled.products_dropped"] {
                let s = stage_rhs(sys, st, p, 4);
                let fs = |x: &[f64], dx: &mut [f64]| s.eval(0.0, x, &[], dx).unwrap();
                extra += &format!(" gap_{st}={}", fmt(&gap(&traj(&fs, x0, *ts, h, dt), &tp)));
            }
            let thmax = tp.iter().map(|x| x[2].abs()).fold(0.0, f64::max);
            out += &format!("RUN slip {name} T={ts} box={} l1={} l2gap={} thmax={thmax:.4e}{extra}\n", fmt_box(&bx), fmt(&l1), fmt(&gap(&tl, &tp)));
            // No slip.
            let pn = Params { n: Some(1000.0), ..p.clone() };
            let sys = &crate::lab5_trailer_noslip::SYSTEM;
            let x0n = [x0[1], x0[2], x0[3]];
            let proj = stage_rhs(sys, "project", &pn, 3);
            let lin = stage_rhs(sys, "state_noslip", &pn, 3);
            let fp = |x: &[f64], dx: &mut [f64]| proj.eval(0.0, x, &[], dx).unwrap();
            let fl = |x: &[f64], dx: &mut [f64]| lin.eval(0.0, x, &[], dx).unwrap();
            let tp = traj(&fp, &x0n, *tn, h, dt);
            let tl = traj(&fl, &x0n, *tn, h, dt);
            let bx = widen(&ranges(&tp));
            let mut l1 = vec![0.0; 3];
            let mut l1pen = vec![0.0; 3];
            let settle: f64 = 8e-3;
            let hp: f64 = 5e-6;
            let pr = penalty_rhs(&pn);
            for x in grid(&bx, 7) {
                let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
                fp(&x, &mut a);
                fl(&x, &mut b);
                for i in 0..3 {
                    l1[i] = f64::max(l1[i], (a[i] - b[i]).abs());
                }
                // Penalty: settle from the constrained state, compare r' at the settled state.
                let mut z = on_constraint(&pn, &x);
                for _ in 0..((settle / hp).round() as usize) {
                    rk4(&pr, &mut z, hp);
                }
                let mut dz = [0.0; 4];
                pr(&z, &mut dz);
                let xs = [z[3], z[1], -z[0]];
                let mut c = [0.0; 3];
                fp(&xs, &mut c);
                let pe = [dz[3], z[3], -z[2]];
                for i in 0..3 {
                    l1pen[i] = f64::max(l1pen[i], (pe[i] - c[i]).abs());
                }
            }
            let mut pen = vec![];
            let mut vlat_max = 0.0f64;
            for nn in [10.0, 100.0, 1000.0, 10000.0] {
                let pq = Params { n: Some(nn), ..p.clone() };
                let f = penalty_rhs(&pq);
                let hz = (5e-5f64).min(0.3 / (nn * 10.0));
                let hz = dt / (dt / hz).ceil();
                let tz = traj(&f, &on_constraint(&pq, &x0n), *tn, hz, dt);
                if nn == 1000.0 {
                    let d = pq.data();
                    vlat_max = tz.iter().map(|z| axle_velocity(&d, z[1], z[2], z[3]).0.abs()).fold(0.0, f64::max);
                }
                let tx: Vec<Vec<f64>> = tz.iter().map(|z| vec![z[3], z[1], -z[0]]).collect();
                pen.push(gap(&tx, &tp).into_iter().fold(0.0, f64::max));
            }
            // Eigenvalue shift of the penalty model at N = 1000 (engine coordinates) against the
            // constrained linear model.
            let ej = jacobian(&penalty_rhs(&pn), 4);
            let ee = xval::math::eigenvalues(&ej, 4);
            let cj = jacobian(&fl, 3);
            let ce = xval::math::eigenvalues(&cj, 3);
            let m = xval::math::match_eigenvalues(&ce, &ee);
            let rel = m.iter().map(|(i, j)| ((ce[*i][0] - ee[*j][0]).hypot(ce[*i][1] - ee[*j][1])) / ce[*i][0].hypot(ce[*i][1])).fold(0.0, f64::max);
            let abs = m.iter().map(|(i, j)| (ce[*i][0] - ee[*j][0]).hypot(ce[*i][1] - ee[*j][1])).fold(0.0, f64::max);
            let thmax = tp.iter().map(|x| x[1].abs()).fold(0.0, f64::max);
            out += &format!(
                "RUN noslip {name} T={tn} box={} l1={} l1pen={} l2gap={} pen={} eigshift_rel={rel:.4e} eigshift_abs={abs:.4e} fast={:.4e} thmax={thmax:.4e} vlat_max={:.4e}\n",
                fmt_box(&bx), fmt(&l1), fmt(&l1pen), fmt(&gap(&tl, &tp)), fmt(&pen), ee.last().unwrap()[0], vlat_max
            );
            out
        })).collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for l in lines {
        print!("{l}");
    }
}
