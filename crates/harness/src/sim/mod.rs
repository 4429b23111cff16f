//! Layer 3: simulation: the engine side ([`engine`]), the hand-side integrators
//! ([`integrate`]: RK4 at the run's timestep, the DOP853 truth), located events, and every rung
//! of a run ([`run`]: the timestep ladder, the penalty ladder, each stage's integrations).

pub mod engine;
pub mod events;
pub mod integrate;
pub mod linearise;
pub mod penalty;
pub mod run;
pub mod samples;
pub mod sweeps;
pub mod tally;
