//! L-SHADE (skeleton: the full implementation follows).

use crate::{Bounds, Budget, EvalMode, Objective, Observer, OptError, OptResult, Optimizer};

/// L-SHADE optimizer (work in progress).
#[derive(Debug, Clone)]
pub struct LShade {
    pop: usize,
    mode: EvalMode,
}

impl LShade {
    /// A new optimizer with population `pop` (0 = the algorithm's default).
    pub fn with_population(pop: usize) -> Self {
        Self {
            pop,
            mode: EvalMode::Faithful,
        }
    }

    /// Set the evaluation mode.
    pub fn mode(mut self, mode: EvalMode) -> Self {
        self.mode = mode;
        self
    }
}

impl Optimizer for LShade {
    fn name(&self) -> String {
        "L-SHADE".to_string()
    }

    fn validate(&self) -> Result<(), OptError> {
        let _ = (self.pop, self.mode);
        Err(OptError::InvalidParameter {
            algorithm: "L-SHADE",
            name: "implementation",
            reason: "not implemented yet".to_string(),
        })
    }

    fn run(
        &self,
        _objective: &dyn Objective,
        _bounds: &Bounds,
        _budget: Budget,
        _seed: u64,
        _observer: &mut dyn Observer,
    ) -> Result<OptResult, OptError> {
        self.validate()?;
        Ok(OptResult {
            best_x: Vec::new(),
            best_f: f64::INFINITY,
            evaluations: 0,
            iterations: 0,
            history: Vec::new(),
            history_evals: Vec::new(),
            nan_evaluations: 0,
            stop_reason: crate::StopReason::MaxIterations,
        })
    }
}
