//! L5's engine side, measured once per run: the engine's eigenvalues at the operating point,
//! from `mjd_transitionFD` (lambda_c = ln(lambda_d) / h).

use crate::data::results::{Eig, EngineL5};
use crate::math::{eigenvalues, to_continuous};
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
