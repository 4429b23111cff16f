//! Linearisations at an operating point: the engine's, measured once per run (its eigenvalues
//! from `mjd_transitionFD`, lambda_c = ln(lambda_d) / h), and a stage's (its Jacobian by central
//! differences, or a closed form's flow map over one step), which L5 and the sweeps read.

use crate::data::results::{Eig, EngineL5};
use crate::math::{eigenvalues, to_continuous};
use crate::model::forms::StageFn;
use crate::model::layout::MAX_X;
use crate::sim::engine::Engine;

/// The engine's eigenvalues at the operating point `x_op` (the notes' state).
pub fn engine_side(engine: &Engine, x_op: &[f64], eps: f64) -> EngineL5 {
    let h = engine.model.timestep();
    let run = || -> Result<Vec<Eig>, String> {
        let mut data = engine.data(&[]).map_err(|e| e.to_string())?;
        engine.forward_at(&mut data, 0.0, x_op).map_err(|e| e.to_string())?;
        let (a, _) = data.transition_fd(eps, true).map_err(|e| e.to_string())?;
        let n = 2 * engine.model.nv() + engine.model.na();
        Ok(to_continuous(&eigenvalues(&a, n), h))
    };
    match run() {
        Ok(eigenvalues) => EngineL5 { timestep: h, eigenvalues, error: None },
        Err(e) => EngineL5 { timestep: h, eigenvalues: vec![], error: Some(e) },
    }
}

/// The stage's eigenvalues at `x_op` (L5's module doc): None when the stage cannot be evaluated there.
pub fn hand_side(f: &dyn StageFn, x_op: &[f64], eps: f64, h: f64) -> Result<Vec<Eig>, String> {
    let n = x_op.len();
    let mut probe = [0.0; MAX_X];
    if f.closed_form(0.0, x_op, &mut probe[..n], &mut [0.0; MAX_X][..n]).is_some() {
        // The flow map over one step, differentiated in x(0).
        let mut j = vec![0.0; n * n];
        for k in 0..n {
            let (mut xp, mut xm) = (x_op.to_vec(), x_op.to_vec());
            xp[k] += eps;
            xm[k] -= eps;
            let (mut a, mut b, mut d) = ([0.0; MAX_X], [0.0; MAX_X], [0.0; MAX_X]);
            f.closed_form(h, &xp, &mut a[..n], &mut d[..n]).expect("closed form").map_err(|e| e.to_string())?;
            f.closed_form(h, &xm, &mut b[..n], &mut d[..n]).expect("closed form").map_err(|e| e.to_string())?;
            for i in 0..n {
                j[i * n + k] = (a[i] - b[i]) / (2.0 * eps);
            }
        }
        return Ok(to_continuous(&eigenvalues(&j, n), h));
    }
    // The whole state the stage integrates is one block.
    let m = f.augmented_initial(0.0, x_op, &[]).map_or(x_op.len(), |y| y.len());
    hand_side_block(f, x_op, eps, &(0..m).collect::<Vec<_>>())
}

/// The stage's eigenvalues at `x_op` on the block of state components `block` (indices into the
/// state; a first- or second-order form's state): the Jacobian's rows and columns of the block
/// only, the other components held at `x_op`. None of `hand_side`'s closed-form handling: a
/// closed form is linearised whole.
pub fn hand_side_block(f: &dyn StageFn, x_op: &[f64], eps: f64, block: &[usize]) -> Result<Vec<Eig>, String> {
    let y = f.augmented_initial(0.0, x_op, &[]).unwrap_or_else(|| x_op.to_vec());
    let m = y.len();
    let nb = block.len();
    if let Some(k) = block.iter().find(|k| **k >= m) {
        return Err(format!("block component {k} is outside the state ({m} components)"));
    }
    let mut j = vec![0.0; nb * nb];
    for (col, &k) in block.iter().enumerate() {
        let (mut yp, mut ym) = (y.clone(), y.clone());
        yp[k] += eps;
        ym[k] -= eps;
        let (mut a, mut b) = ([0.0; MAX_X], [0.0; MAX_X]);
        f.eval(0.0, &yp, &[], &mut a[..m]).map_err(|e| e.to_string())?;
        f.eval(0.0, &ym, &[], &mut b[..m]).map_err(|e| e.to_string())?;
        for (row, &i) in block.iter().enumerate() {
            j[row * nb + col] = (a[i] - b[i]) / (2.0 * eps);
        }
    }
    Ok(eigenvalues(&j, nb))
}
