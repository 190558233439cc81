//! The DGMN problem end to end on a generated droplet with known parameters.

use dgmn_degrade::{DgmnParams, Model, ParamRanges, ParamSpace};
use dgmn_droplet::{DropletSpec, Shape, render_ideal};
use dgmn_fit::{FitProblem, fit, render_once};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{EvalMode, NoObserver, Objective};

fn truth() -> DgmnParams {
    ParamSpace::table3(Model::Dgmn)
        .decode(&[60.0, 30.0, 55.0, 25.0, 40.0, 50.0, 50.0])
        .unwrap()
}

fn setup(metric: &str) -> FitProblem {
    let ideal = render_ideal(&DropletSpec::new(Shape::Round, 96, 96, 40.0)).unwrap();
    let real = render_once(
        &ideal,
        &truth(),
        Model::Dgmn,
        &ParamRanges::default(),
        Some(7),
    )
    .unwrap();
    let m = dgmn_iqa::metric_by_name(metric, None).unwrap();
    FitProblem::new(
        &ideal,
        &real,
        Model::Dgmn,
        &ParamRanges::default(),
        m.as_ref(),
        7,
    )
    .unwrap()
}

#[test]
fn truth_with_the_same_noise_seed_scores_zero_and_others_do_not() {
    let p = setup("ssim");
    let x = ParamSpace::table3(Model::Dgmn).encode(&truth());
    let at_truth = p.objective().evaluate(&x);
    assert!(at_truth.abs() < 1e-6, "{at_truth}");
    let elsewhere = p.objective().evaluate(&[10.0; 7]);
    assert!(elsewhere > 10.0 * at_truth.max(1e-4), "{elsewhere}");
    // another noise seed: worse than zero (the floor of a fit)
    let other = p.render_seeded(&truth(), Some(8)).unwrap();
    assert!(p.distance(&other).unwrap() > 1e-4);
}

#[test]
fn fit_improves_on_the_box_centre_and_is_thread_count_independent() {
    let p = setup(dgmn_iqa::DEFAULT_METRIC);
    let centre = p.objective().evaluate(&[50.0; 7]);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                fit(
                    &p,
                    AlgoSpec::Misabo,
                    6,
                    5,
                    3,
                    EvalMode::Parallel,
                    &mut NoObserver,
                )
                .unwrap()
            })
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(a.x, b.x);
    assert_eq!(a.history, b.history);
    assert!(a.score <= centre, "fit {} vs centre {centre}", a.score);
    assert!(a.evaluations > 30);
    assert_eq!(a.history.len(), 5);
    assert!(a.time.render_s > 0.0 && a.time.score_s > 0.0);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let ideal = ndarray::Array2::<f32>::ones((40, 40));
    let real = ndarray::Array2::<f32>::ones((40, 41));
    let m = dgmn_iqa::metric_by_name("ssim", None).unwrap();
    let e = FitProblem::new(
        &ideal,
        &real,
        Model::Dgmn,
        &ParamRanges::default(),
        m.as_ref(),
        0,
    );
    assert!(matches!(e, Err(dgmn_fit::FitError::ShapeMismatch { .. })));
    let p = setup("ssim");
    let e = fit(
        &p,
        AlgoSpec::Misabo,
        1,
        5,
        0,
        EvalMode::Faithful,
        &mut NoObserver,
    );
    assert!(matches!(e, Err(dgmn_fit::FitError::Optim(_))), "{e:?}");
}
