//! No allocation inside the step loops: MuJoCo stepping with callbacks, the hand RK4 and every
//! stage form's evaluation allocate nothing per step. Counted by a global allocator on the
//! calling thread; the same grid with 4x the steps must cost the same allocations.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use xval::data::config::SystemConfig;
use xval::data::traj::Grid;
use xval::sim::engine::Engine;
use xval::sim::integrate::rk4;

struct Counting;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = COUNT.with(|c| c.get());
    let r = f();
    (COUNT.with(|c| c.get()) - before, r)
}

#[test]
fn step_loops_do_not_allocate() {
    // hw_p1 run_b: an input through the control callback at every RK4 stage, and an energy stage.
    let sys = xval_systems::all().into_iter().find(|s| s.id() == "hw_p1_cart_spring_pendulum").unwrap();
    let cfg = SystemConfig::load(&xval_systems::data_dir().join(format!("{}.toml", sys.id()))).unwrap();
    let p = xval::pipeline::prepare(sys, &cfg, "run_b").unwrap();
    let mjcf = xval_systems::mjcf_dir().join(format!("{}.xml", sys.id()));
    let grid = Grid::new(4.0, &[1e-3], 100).unwrap();
    let stop = |_: &[f64]| -> Option<&'static str> { None };
    let mut counts = vec![];
    for h in [1e-3, 2.5e-4] {
        let engine = Engine::load(sys, &*p.bound, &mjcf, h).unwrap();
        let (n, traj) = allocations(|| engine.simulate(&p.waves, &p.y0, &grid, &stop).unwrap());
        assert_eq!(traj.steps as f64, (4.0 / h).round());
        let stages = p.bound.stages();
        let (m, _) = allocations(|| {
            for st in &stages {
                let t = rk4(&*st.f, &p.waves, &p.y0, &grid, h, &stop);
                assert!(t.failure.is_none() || st.name.ends_with("state"));
            }
        });
        counts.push((n, m));
    }
    assert_eq!(counts[0], counts[1], "allocations (engine, hand RK4) at 4000 and 16000 steps: {counts:?}");

    // One evaluation of each form allocates nothing at all.
    let stages = p.bound.stages();
    let mut dy = [0.0; 4];
    for st in &stages {
        let (n, _) = allocations(|| st.f.eval(0.3, &[0.1, 0.4, -0.2, 1.1], &[1.5], &mut dy));
        assert_eq!(n, 0, "{} allocates", st.name);
    }
}

/// The tire and penalty forces of lab 5 go through the passive callback at every RK4 stage: the
/// engine's step loop with the hook and every stage's evaluation allocate nothing per step.
#[test]
fn passive_hook_loops_do_not_allocate() {
    for id in ["lab5_trailer", "lab5_trailer_noslip"] {
        let sys = xval_systems::all().into_iter().find(|s| s.id() == id).unwrap();
        let cfg = SystemConfig::load(&xval_systems::data_dir().join(format!("{id}.toml"))).unwrap();
        let p = xval::pipeline::prepare(sys, &cfg, "run_a").unwrap();
        let mjcf = xval_systems::mjcf_dir().join(format!("{id}.xml"));
        let grid = Grid::new(0.4, &[1e-4], 100).unwrap();
        let stop = |_: &[f64]| -> Option<&'static str> { None };
        let mut counts = vec![];
        for h in [1e-4, 2.5e-5] {
            let engine = Engine::load(sys, &*p.bound, &mjcf, h).unwrap();
            let (n, traj) = allocations(|| engine.simulate(&p.waves, &p.y0, &grid, &stop).unwrap());
            assert_eq!(traj.steps as f64, (0.4 / h).round());
            counts.push(n);
        }
        assert_eq!(counts[0], counts[1], "{id}: engine allocations at 4000 and 16000 steps: {counts:?}");
        let stages = p.bound.stages();
        let mut dy = [0.0; 4];
        let n = p.y0.len();
        for st in &stages {
            let (a, _) = allocations(|| st.f.eval(0.3, &p.y0, &[], &mut dy[..n]));
            assert_eq!(a, 0, "{id} {} allocates", st.name);
        }
    }
}
