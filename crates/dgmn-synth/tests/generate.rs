//! The sample generator: determinism in (seed, index), agreement with
//! `dgmn_degrade::Renderer`, jitter semantics, multi-fit sampling, errors.

use dgmn_degrade::{DgmnParams, Model, ParamRanges, RenderOptions, Renderer};
use dgmn_droplet::{RandomDropletConfig, Shape};
use dgmn_synth::{Centre, Generator, Planner, SampleRenderer, SynthConfig};

fn centre(name: &str, na: f64, kd: usize, gk: usize) -> Centre {
    Centre::new(
        name,
        DgmnParams {
            na,
            kd,
            ks: 0.5,
            gk,
            gs: 3.0,
            kv: 40.0,
            theta: 90.0,
        },
    )
}

fn config(centres: Vec<Centre>) -> SynthConfig {
    let mut c = SynthConfig::new(centres);
    c.size = 96;
    c.count = 50;
    c.seed = 11;
    c.droplet = RandomDropletConfig {
        px_per_um: 2.0,
        ..RandomDropletConfig::default()
    };
    c
}

#[test]
fn sample_renderer_matches_the_degrade_renderer_bit_for_bit() {
    let planner = Planner::new(config(vec![centre("a", 0.1, 31, 31)])).unwrap();
    let (kd, gk, kv) = planner.max_kernels();
    let theta = planner.theta_range();
    let mut ours =
        SampleRenderer::new(96, 96, kd, gk, kv, theta, RenderOptions::default()).unwrap();
    let mut ranges = ParamRanges::table3();
    ranges.kd[1] = kd;
    ranges.gk[1] = gk;
    ranges.kv = [ranges.kv[0].min(kv), kv];
    ranges.theta = theta;
    for model in [Model::Dgmn, Model::M1] {
        for i in [0u64, 7, 3] {
            let plan = planner.plan(i).unwrap();
            assert!((theta[0]..=theta[1]).contains(&plan.params.theta));
            let ideal = dgmn_droplet::render_ideal(plan.droplet().unwrap()).unwrap();
            let reference = Renderer::new(ideal.view(), &ranges, RenderOptions::default()).unwrap();
            assert_eq!(reference.fft_dim(), ours.fft_dim());
            let mut scratch = reference.scratch();
            let mut want = ndarray::Array2::zeros((96, 96));
            reference
                .render(
                    &plan.params,
                    model,
                    Some(plan.noise_seed),
                    &mut scratch,
                    &mut want,
                )
                .unwrap();
            let mut got = ndarray::Array2::zeros((96, 96));
            ours.render(ideal.view(), &plan.params, model, plan.noise_seed, &mut got)
                .unwrap();
            assert!(got == want, "sample {i}, {model}: renders differ");
        }
    }
}

#[test]
fn samples_follow_from_seed_and_index_only() {
    let cfg = config(vec![centre("a", 0.1, 31, 31)]);
    let a = Planner::new(cfg.clone()).unwrap();
    let b = Planner::new(cfg.clone()).unwrap();
    let mut g1 = Generator::new(&a).unwrap();
    let mut g2 = Generator::new(&b).unwrap();
    // Different orders, fresh vs. used generators: the same images.
    let mut first = Vec::new();
    for i in [4u64, 9, 2] {
        let (s, d) = g1.generate(&a.plan(i).unwrap()).unwrap();
        first.push((s.clone(), d.clone()));
    }
    for (k, i) in [2u64, 9, 4].iter().enumerate() {
        let (s, d) = g2.generate(&b.plan(*i).unwrap()).unwrap();
        let (s0, d0) = &first[2 - k];
        assert!(s == s0 && d == d0, "sample {i} depends on generation order");
    }
    assert_eq!(a.plan(5).unwrap(), b.plan(5).unwrap());
    assert_ne!(a.plan(5).unwrap().x, a.plan(6).unwrap().x);
    assert_eq!(
        a.manifest_row(&a.plan(5).unwrap()),
        b.manifest_row(&b.plan(5).unwrap())
    );
    // Another seed, other samples; another count, the same samples.
    let mut other = cfg.clone();
    other.seed = 12;
    assert_ne!(
        Planner::new(other).unwrap().plan(5).unwrap().x,
        a.plan(5).unwrap().x
    );
    let mut bigger = cfg;
    bigger.count = 5000;
    assert_eq!(
        Planner::new(bigger).unwrap().plan(5).unwrap(),
        a.plan(5).unwrap()
    );
    assert!(a.plan(50).is_err());
}

#[test]
fn jitter_zero_reproduces_the_fit_and_jitter_stays_within_its_band() {
    let c = centre("a", 0.1, 31, 41);
    let mut cfg = config(vec![c.clone()]);
    cfg.jitter = 0.0;
    let p = Planner::new(cfg.clone()).unwrap();
    for i in 0..5 {
        assert_eq!(p.plan(i).unwrap().params, c.params);
    }
    cfg.jitter = 0.1;
    let p = Planner::new(cfg).unwrap();
    let r = ParamRanges::table3();
    let (mut na_lo, mut na_hi) = (f64::MAX, f64::MIN);
    for i in 0..50 {
        let q = p.plan(i).unwrap().params;
        let band = |lo: f64, hi: f64| 0.1 * (hi - lo) + 1e-9;
        assert!((q.na - c.params.na).abs() <= band(r.na[0], r.na[1]));
        assert!((q.ks - c.params.ks).abs() <= band(r.ks[0], r.ks[1]));
        // Odd sizes: the band plus one bin.
        assert!((q.kd as f64 - 31.0).abs() <= band(11.0, 131.0) + 2.0);
        assert!(q.kd % 2 == 1 && q.gk % 2 == 1);
        assert!((r.theta[0]..=r.theta[1]).contains(&q.theta));
        na_lo = na_lo.min(q.na);
        na_hi = na_hi.max(q.na);
        let (kd, gk, kv) = p.max_kernels();
        assert!(q.kd <= kd && q.gk <= gk && q.kv <= kv);
        // The droplet flies along the motion blur.
        assert_eq!(p.plan(i).unwrap().droplet().unwrap().angle_deg, q.theta);
    }
    assert!(na_hi - na_lo > 0.01, "jitter too narrow: {na_lo}..{na_hi}");
}

#[test]
fn many_fits_are_all_used_and_each_sample_stays_near_its_fit() {
    let fits = vec![centre("a", 0.05, 21, 31), centre("b", 0.13, 101, 91)];
    let p = Planner::new(config(fits.clone())).unwrap();
    let mut used = [0usize; 2];
    let mut shapes = std::collections::HashSet::new();
    for i in 0..50 {
        let plan = p.plan(i).unwrap();
        used[plan.fit] += 1;
        shapes.insert(plan.shape());
        let c = &fits[plan.fit].params;
        assert!((plan.params.na - c.na).abs() <= 0.0124);
        assert!((plan.params.kd as f64 - c.kd as f64).abs() <= 14.0);
    }
    assert!(used[0] > 10 && used[1] > 10, "{used:?}");
    assert_eq!(shapes.len(), 3);
}

#[test]
fn bad_settings_are_clear_errors() {
    let mut cfg = config(vec![centre("my-fit", 0.1, 31, 31)]);
    cfg.centres[0].params.theta = 0.0; // horizontal flight, outside Table 3's [80, 100]
    let e = Planner::new(cfg.clone()).unwrap_err().to_string();
    assert!(
        e.contains("my-fit") && e.contains("theta") && e.contains("--ranges"),
        "{e}"
    );
    cfg.ranges = ParamRanges::table3().with_theta(-10.0, 10.0);
    assert!(Planner::new(cfg.clone()).is_ok());
    cfg.shapes = vec![Shape::Round];
    let p = Planner::new(cfg.clone()).unwrap();
    assert!((0..20).all(|i| p.plan(i).unwrap().shape() == Some(Shape::Round)));
    cfg.centres.clear();
    assert!(
        Planner::new(cfg)
            .unwrap_err()
            .to_string()
            .contains("--fits")
    );
}

#[test]
fn a_sideways_flight_far_from_table_3_angles_renders() {
    // Flight along +x (θ around 0°, like the photographs x1–x9), ranges to match: the grid
    // is planned for this θ envelope, not Table 3's 80°–100°, so every sample renders.
    let mut c = centre("sideways", 0.1, 31, 31);
    c.params.theta = 0.0;
    c.params.kv = 45.0;
    let mut cfg = config(vec![c]);
    cfg.ranges = ParamRanges::table3().with_theta(-10.0, 10.0);
    cfg.jitter = 0.3;
    let planner = Planner::new(cfg).unwrap();
    let [lo, hi] = planner.theta_range();
    assert!(
        lo < 0.0 && hi > 0.0 && lo >= -10.0 && hi <= 10.0,
        "{lo} {hi}"
    );
    let mut g = Generator::new(&planner).unwrap();
    let (gr, gc) = g.fft_dim();
    assert!(
        gc > gr,
        "a horizontal streak needs the wider grid across columns: {gr}×{gc}"
    );
    for i in 0..20 {
        let plan = planner.plan(i).unwrap();
        assert!((lo..=hi).contains(&plan.params.theta));
        let (_, degraded) = g.generate(&plan).unwrap();
        assert!(degraded.iter().all(|v| v.is_finite()));
    }
}
