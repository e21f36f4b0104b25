//! `Engine::run`: a semi-active run without stops goes through its dedicated loop
//! ([`crate::semiactive`]), every other run through the general one of [`crate::engine`].
//! Kept apart so that the engine does not depend on the loop that depends on it.

use hvrs_model::plant::State;
use hvrs_model::road::RoadSource;

use crate::engine::{run_dispatched, Engine, Recorder, RunReport};
use crate::error::SimError;

impl Engine {
    /// Runs the configuration over a road source, calling `recorder` every `decimate` steps.
    /// The loop is compiled for the best instruction set of this CPU (same bits on all).
    pub fn run(
        &mut self,
        road: &mut dyn RoadSource,
        recorder: Option<Recorder<'_>>,
        decimate: u64,
    ) -> Result<RunReport, SimError> {
        // Semi-active without stops: the dedicated loop (the same bits as the general one).
        if recorder.is_none() && self.pwm_groupable() {
            let (metrics, x) = crate::semiactive::run_one(self, road)?;
            return Ok(RunReport {
                metrics,
                audit: None,
                final_state: State::from(x),
                mode_switches: 0,
            });
        }
        run_dispatched(self, road, recorder, decimate)
    }
}
