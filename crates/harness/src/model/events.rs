//! The located events a system declares (see [`crate::sim::events`] for how both sides find
//! them).

/// What happens at an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventAction {
    /// The run ends at the located time.
    Stop,
    /// The run goes on with other inputs (a latch: Lab 3's torque stays off after 5000 rpm).
    /// The run says which (`[runs.<name>.switch]`); a run that does not, stops here instead.
    /// The switch is resolved to the step on the fixed-step sides: the step in which the
    /// crossing is located ends with the old inputs and every later step uses the new ones
    /// (MuJoCo can only change its inputs between steps of its own size). The reference
    /// switches at the located time itself.
    Switch,
}

/// A located event a system declares.
#[derive(Debug, Clone, Copy)]
pub struct EventSpec {
    /// The notes' words for it (reports show them).
    pub name: &'static str,
    pub action: EventAction,
}

/// Most located events a system may declare (fixed scratch space, no allocation per step).
pub const MAX_EVENTS: usize = 8;
