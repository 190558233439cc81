//! The engine against a toy forward model (independent of the DGMN renderer).

use dgmn_fit::{Distance, FitError, FitObjective, Forward, run_fit};
use dgmn_optim::{
    Bounds, Budget, Control, EvalMode, Evaluator, IterationInfo, NoObserver, Objective, Observer,
    OptError, OptResult, Optimizer, rng_from_seed,
};
use ndarray::Array2;
use rand::Rng as _;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Image = a bright background with a dark disc whose radius and darkness
/// are the two parameters (x in (0,100)^2 maps to radius 5..25, level 0..1).
struct Disc {
    scratches: AtomicUsize,
}

#[derive(Clone, Debug)]
struct DiscParams {
    radius: f64,
    level: f32,
}

impl Forward for Disc {
    type Scratch = Vec<f32>;
    type Params = DiscParams;
    fn dim(&self) -> usize {
        2
    }
    fn shape(&self) -> (usize, usize) {
        (32, 32)
    }
    fn scratch(&self) -> Vec<f32> {
        self.scratches.fetch_add(1, Ordering::SeqCst);
        vec![0.0; 4]
    }
    fn decode(&self, x: &[f64]) -> Result<DiscParams, FitError> {
        if x.len() != 2 {
            return Err(FitError::Decode(format!(
                "expected 2 values, got {}",
                x.len()
            )));
        }
        Ok(DiscParams {
            radius: 5.0 + 0.2 * x[0],
            level: (x[1] / 100.0) as f32,
        })
    }
    fn render(
        &self,
        p: &DiscParams,
        s: &mut Vec<f32>,
        out: &mut Array2<f32>,
    ) -> Result<(), FitError> {
        if p.radius > 24.0 {
            return Err(FitError::Render("radius too large for this toy".into()));
        }
        s[0] += 1.0;
        for ((r, c), v) in out.indexed_iter_mut() {
            let d = ((r as f64 - 16.0).powi(2) + (c as f64 - 16.0).powi(2)).sqrt();
            // soft edge so that the score is continuous in the radius
            let t = ((p.radius - d) + 0.5).clamp(0.0, 1.0) as f32;
            *v = 1.0 - t * (1.0 - p.level);
        }
        Ok(())
    }
}

struct Mse(Array2<f32>);
impl Distance for Mse {
    fn distance(&self, c: &Array2<f32>) -> Result<f64, FitError> {
        Ok(self
            .0
            .iter()
            .zip(c.iter())
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum::<f64>()
            / c.len() as f64)
    }
}

/// Random search in batches, through the library's Evaluator.
struct RandomSearch {
    batch: usize,
    mode: EvalMode,
}
impl Optimizer for RandomSearch {
    fn name(&self) -> String {
        "random".into()
    }
    fn validate(&self) -> Result<(), OptError> {
        Ok(())
    }
    fn run(
        &self,
        obj: &dyn Objective,
        b: &Bounds,
        budget: Budget,
        seed: u64,
        obs: &mut dyn Observer,
    ) -> Result<OptResult, OptError> {
        let mut ev = Evaluator::new(obj, b, budget, self.mode, obs)?;
        let mut rng = rng_from_seed(seed);
        let d = b.dim();
        let mut xs = vec![0.0; self.batch * d];
        let mut f = vec![0.0; self.batch];
        while ev.should_continue() {
            for (i, v) in xs.iter_mut().enumerate() {
                let k = i % d;
                *v = rng.random_range(b.lower()[k]..b.upper()[k]);
            }
            ev.eval_batch(&xs, &mut f);
            if !ev.end_iteration() {
                break;
            }
        }
        Ok(ev.finish())
    }
}

fn problem(truth: &DiscParams) -> FitObjective<Disc> {
    let fw = Disc {
        scratches: AtomicUsize::new(0),
    };
    let mut real = Array2::zeros((32, 32));
    let mut s = fw.scratch();
    fw.render(truth, &mut s, &mut real).unwrap();
    FitObjective::new(fw, Box::new(Mse(real)))
}

#[test]
fn recovers_the_truth_of_a_toy_and_reuses_buffers() {
    let truth = DiscParams {
        radius: 11.0,
        level: 0.3,
    };
    for mode in [EvalMode::Faithful, EvalMode::Parallel] {
        let obj = problem(&truth);
        let opt = RandomSearch { batch: 20, mode };
        let out = run_fit(&obj, &opt, Budget::iterations(100), 3, &mut NoObserver).unwrap();
        assert_eq!(out.evaluations, 2000);
        assert_eq!(out.history.len(), 100);
        assert!((out.params.radius - 11.0).abs() < 0.6, "{:?}", out.params);
        assert!((out.params.level - 0.3).abs() < 0.1, "{:?}", out.params);
        assert!(out.score < 1e-3);
        assert_eq!(out.time.evaluations, 2000);
        assert!(out.time.render_s > 0.0 && out.time.score_s > 0.0);
        // one scratch for the reference render, then at most one per thread
        let made = obj.forward().scratches.load(Ordering::SeqCst);
        assert!(
            made <= 2 + rayon::current_num_threads(),
            "{made} scratch buffers"
        );
    }
}

#[test]
fn parallel_and_sequential_agree() {
    let truth = DiscParams {
        radius: 9.0,
        level: 0.5,
    };
    let a = run_fit(
        &problem(&truth),
        &RandomSearch {
            batch: 10,
            mode: EvalMode::Faithful,
        },
        Budget::iterations(20),
        11,
        &mut NoObserver,
    )
    .unwrap();
    let b = run_fit(
        &problem(&truth),
        &RandomSearch {
            batch: 10,
            mode: EvalMode::Parallel,
        },
        Budget::iterations(20),
        11,
        &mut NoObserver,
    )
    .unwrap();
    assert_eq!(a.x, b.x);
    assert_eq!(a.history, b.history);
}

#[test]
fn failures_count_as_infinite_and_are_reported() {
    let truth = DiscParams {
        radius: 9.0,
        level: 0.5,
    };
    let obj = problem(&truth);
    // radius > 24 fails: x0 > 95
    assert!(obj.evaluate(&[99.0, 50.0]).is_nan());
    assert_eq!(obj.failures(), 1);
    assert!(matches!(obj.take_first_error(), Some(FitError::Render(_))));
    let out = run_fit(
        &obj,
        &RandomSearch {
            batch: 10,
            mode: EvalMode::Parallel,
        },
        Budget::iterations(10),
        1,
        &mut NoObserver,
    )
    .unwrap();
    assert!(out.score.is_finite());
    assert!(
        out.failed_evaluations > 0,
        "some of 100 random points have x0 > 95"
    );
}

#[test]
fn observer_stop_keeps_the_best() {
    let truth = DiscParams {
        radius: 9.0,
        level: 0.5,
    };
    let obj = problem(&truth);
    let mut seen = 0;
    let mut stop_at_3 = |i: &IterationInfo<'_>| {
        seen = i.iteration;
        if i.iteration == 3 {
            Control::Stop
        } else {
            Control::Continue
        }
    };
    let out = run_fit(
        &obj,
        &RandomSearch {
            batch: 10,
            mode: EvalMode::Faithful,
        },
        Budget::iterations(50),
        1,
        &mut stop_at_3,
    )
    .unwrap();
    assert_eq!(seen, 3);
    assert_eq!(out.iterations, 3);
    assert_eq!(out.stop_reason, dgmn_optim::StopReason::Observer);
    assert!(out.score.is_finite());
}

#[test]
fn a_generation_scored_at_once_equals_one_by_one() {
    use dgmn_optim::Objective;
    let truth = DiscParams {
        radius: 9.0,
        level: 0.4,
    };
    let obj = problem(&truth);
    let xs: Vec<f64> = (0..12)
        .flat_map(|i| [8.0 * i as f64, 95.0 - 7.0 * i as f64])
        .collect();
    let one: Vec<f64> = xs.chunks_exact(2).map(|x| obj.evaluate(x)).collect();
    for parallel in [false, true] {
        let mut out = vec![0.0; 12];
        obj.evaluate_batch(&xs, &mut out, parallel);
        assert_eq!(out, one, "parallel = {parallel}");
    }
    assert_eq!(obj.time_split().evaluations, 36);
}
