//! Physics checks of the kernels.

use dgmn_optics::*;

/// Radial profile minimum along the central row, refined by a parabola.
fn first_minimum_px(k: &Kernel) -> f64 {
    let a = k.array();
    let c = a.nrows() / 2;
    let row: Vec<f64> = (0..=c).map(|j| a[[c, c + j]]).collect();
    for j in 1..row.len() - 1 {
        if row[j] < row[j - 1] && row[j] <= row[j + 1] {
            let (y0, y1, y2) = (row[j - 1], row[j], row[j + 1]);
            let d = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2);
            return j as f64 + d;
        }
    }
    panic!("no minimum found");
}

#[test]
fn airy_first_dark_ring_at_0_61_lambda_over_na() {
    for &(na, ks, lambda) in &[(0.1, 0.25, 0.55), (0.05, 0.5, 0.55), (0.12, 0.1, 0.65)] {
        let r0_um = airy_first_zero_um(na, lambda);
        assert!((r0_um - 0.61 * lambda / na).abs() < 0.002 * r0_um);
        let r0_px = r0_um / ks;
        let kd = 2 * (4.0 * r0_px).ceil() as usize + 1;
        let k = airy_kernel(na, kd, ks, lambda).unwrap();
        let rmin_um = first_minimum_px(&k) * ks;
        assert!(
            (rmin_um - r0_um).abs() < 0.02 * r0_um,
            "na={na} ks={ks}: minimum at {rmin_um} µm, expected {r0_um} µm"
        );
    }
}

#[test]
fn airy_encircled_energy_about_84_percent() {
    // Large Airy radius (12 px) and a kernel reaching ~15 rings.
    let (na, ks, lambda) = (0.05, 0.5583, 0.55);
    let r0_px = airy_first_zero_um(na, lambda) / ks;
    let kd = 2 * (15.0 * r0_px) as usize + 1;
    let k = airy_kernel(na, kd, ks, lambda).unwrap();
    let a = k.array();
    let c = (kd / 2) as f64;
    let rmax = c; // inscribed circle
    let (mut e0, mut emax) = (0.0, 0.0);
    for ((i, j), &v) in a.indexed_iter() {
        let r = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2)).sqrt();
        if r <= r0_px {
            e0 += v;
        }
        if r <= rmax {
            emax += v;
        }
    }
    let vpp = 2.0 * std::f64::consts::PI * na * ks / lambda;
    let expected = airy_encircled_energy(vpp * r0_px) / airy_encircled_energy(vpp * rmax);
    assert!((airy_encircled_energy(3.8317) - 0.838).abs() < 0.001);
    let ratio = e0 / emax;
    assert!(
        (ratio - expected).abs() < 0.01,
        "encircled energy {ratio}, expected {expected}"
    );
    assert!((0.82..0.87).contains(&ratio), "{ratio}");
}

#[test]
fn airy_depends_only_on_na_times_ks() {
    let a = airy_kernel(0.1, 31, 0.5, 0.55).unwrap();
    let b = airy_kernel(0.05, 31, 1.0, 0.55).unwrap();
    let d = (a.array() - b.array()).mapv(f64::abs).sum();
    assert!(d < 1e-12, "{d}");
}

#[test]
fn airy_supersampling_converges() {
    // Smallest Airy of Table 3 (NA·k_s = 0.151): ~2.2 px core.
    let fine = airy_kernel_with(
        0.151,
        21,
        1.0,
        &AiryOptions {
            wavelength_um: 0.55,
            supersample: Supersample::Fixed(16),
        },
    )
    .unwrap();
    let auto = airy_kernel(0.151, 21, 1.0, 0.55).unwrap();
    let point = airy_kernel_with(
        0.151,
        21,
        1.0,
        &AiryOptions {
            wavelength_um: 0.55,
            supersample: Supersample::Fixed(1),
        },
    )
    .unwrap();
    let e_auto = (fine.array() - auto.array()).mapv(f64::abs).sum();
    let e_point = (fine.array() - point.array()).mapv(f64::abs).sum();
    assert!(e_auto < 0.01, "auto supersampling L1 error {e_auto}");
    assert!(e_point > 3.0 * e_auto, "point {e_point} vs auto {e_auto}");
}

#[test]
fn kernels_satisfy_contract() {
    let ks = [
        airy_kernel(0.03, 131, 0.08, 0.55).unwrap(),
        defocus_kernel(121, 10.0, &DefocusMixture::default()).unwrap(),
        defocus_kernel(21, 1.0, &DefocusMixture::default()).unwrap(),
        motion_kernel(50.0, 87.3, MotionModel::Line).unwrap(),
        motion_kernel(35.0, 90.0, MotionModel::Literal).unwrap(),
    ];
    for k in &ks {
        let (r, c) = k.dim();
        assert!(r % 2 == 1 && c % 2 == 1);
        assert!(k.array().iter().all(|&v| v >= 0.0 && v.is_finite()));
        assert!((k.sum() - 1.0).abs() < 1e-12);
    }
    let comp = compose(&[&ks[0], &ks[1], &ks[3]]);
    assert_eq!(comp.dim().0, 131 + 121 + ks[3].dim().0 - 2);
    assert!((comp.sum() - 1.0).abs() < 1e-12);
    assert!(comp.array().iter().all(|&v| v >= 0.0));
}

#[test]
fn gaussian_second_moments() {
    for &sigma in &[0.7, 1.0, 3.0, 7.5] {
        let k = gaussian_kernel(2 * (8.0 * sigma) as usize + 1, sigma).unwrap();
        let m = k.moments();
        let expected = sigma * sigma + 1.0 / 12.0; // pixel box adds 1/12
        assert!(
            (m.var_x - expected).abs() < 1e-3 * expected,
            "{sigma}: {m:?}"
        );
        assert!((m.var_y - expected).abs() < 1e-3 * expected);
        assert!(m.cov_xy.abs() < 1e-12 && m.mean_x.abs() < 1e-12);
    }
    let mix = DefocusMixture::default();
    let gs = 4.0;
    let k = defocus_kernel(81, gs, &mix).unwrap();
    let m = k.moments();
    let expected = gs * gs * mix.variance_factor() + 1.0 / 12.0;
    assert!(
        (m.var_x - expected).abs() < 1e-6 * expected,
        "{m:?} vs {expected}"
    );
    assert!((mix.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert_eq!(mix.len(), 3);
    assert!((mix.scales()[1] - 1.0).abs() < 1e-12);
}

#[test]
fn motion_line_length_and_direction_from_moments() {
    for &theta in &[0.0, 45.0, 90.0, 17.3, 83.0, 101.7, 135.0, 180.0, 271.0] {
        for &kv in &[35.0, 42.6, 50.0] {
            let k = motion_kernel(kv, theta, MotionModel::Line).unwrap();
            let m = k.moments();
            assert!(
                m.mean_x.abs() < 1e-9 && m.mean_y.abs() < 1e-9,
                "{theta}: {m:?}"
            );
            let (major, minor) = m.principal_variances();
            let len = (12.0 * (major - minor)).sqrt();
            assert!(
                (len - kv).abs() < 0.02 * kv,
                "θ={theta} kv={kv}: length {len}"
            );
            assert!(minor < 0.3, "θ={theta}: width variance {minor}");
            let dir = m.major_axis_deg();
            let want = theta.rem_euclid(180.0);
            let diff = (dir - want).abs().min(180.0 - (dir - want).abs());
            assert!(diff < 0.5, "θ={theta}: direction {dir}");
        }
    }
}

#[test]
fn motion_literal_is_a_wedge() {
    // θ = 0: the centre row only (a horizontal line of length N).
    let k = motion_kernel(35.0, 0.0, MotionModel::Literal).unwrap();
    let a = k.array();
    assert_eq!(a.dim(), (35, 35));
    for ((i, _), &v) in a.indexed_iter() {
        assert_eq!(v > 0.0, i == 17);
    }
    // θ = 90: the right half (columns >= centre).
    let k = motion_kernel(35.0, 90.0, MotionModel::Literal).unwrap();
    let m = k.moments();
    assert!(m.mean_x > 8.0, "{m:?}");
    assert!(m.mean_y.abs() < 1e-9);
    // θ = 45: a quarter of the square.
    let k = motion_kernel(35.0, 45.0, MotionModel::Literal).unwrap();
    let nz = k.array().iter().filter(|&&v| v > 0.0).count();
    assert!((nz as f64 / (35.0 * 35.0) - 0.25).abs() < 0.05, "{nz}");
}

#[test]
fn bad_inputs_are_errors() {
    assert!(matches!(
        airy_kernel(0.1, 50, 0.5, 0.55),
        Err(OpticsError::EvenKernelSize { name: "kd", .. })
    ));
    assert!(airy_kernel(f64::NAN, 51, 0.5, 0.55).is_err());
    assert!(airy_kernel(0.1, 51, -1.0, 0.55).is_err());
    assert!(airy_kernel(0.1, 51, 0.5, 0.0).is_err());
    assert!(defocus_kernel(20, 1.0, &DefocusMixture::default()).is_err());
    assert!(defocus_kernel(21, f64::INFINITY, &DefocusMixture::default()).is_err());
    assert!(motion_kernel(f64::NAN, 0.0, MotionModel::Line).is_err());
    assert!(motion_kernel(10.0, f64::NAN, MotionModel::Line).is_err());
    assert!(DefocusMixture::new(vec![1.0], vec![]).is_err());
    assert!(DefocusMixture::new(vec![-1.0], vec![1.0]).is_err());
    assert!(DefocusMixture::sphere_slices(3, 1.5).is_err());
    assert!(Kernel::new(ndarray::Array2::zeros((3, 3))).is_err());
    assert!(Kernel::new(ndarray::Array2::ones((2, 3))).is_err());
    assert!(Kernel::new(ndarray::Array2::from_elem((3, 3), -1.0)).is_err());
    assert!("wedge".parse::<MotionModel>().is_err());
    assert_eq!("LINE".parse::<MotionModel>().unwrap(), MotionModel::Line);
}

#[test]
fn crop_negligible_keeps_mass() {
    let k = defocus_kernel(121, 2.0, &DefocusMixture::single()).unwrap();
    let c = k.crop_negligible(1e-9);
    assert!(c.dim().0 < 61 && c.dim().0 % 2 == 1);
    let m = k.moments();
    let mc = c.moments();
    assert!((m.var_x - mc.var_x).abs() < 1e-6);
}

/// The default mixture's weights are the volume fractions of three slabs of
/// equal thickness of a sphere, checked independently of the closed form in
/// `defocus.rs`: by counting the points of a 3-D lattice inside the unit
/// ball per slab, and against the exact fractions 7/27, 13/27, 7/27.
#[test]
fn default_mixture_weights_are_sphere_slab_volumes() {
    let n = 240usize; // lattice points per axis over [-1, 1]
    let step = 2.0 / n as f64;
    let mut counts = [0u64; 3];
    for a in 0..n {
        let z = -1.0 + (a as f64 + 0.5) * step;
        let slab = (((z + 1.0) / (2.0 / 3.0)) as usize).min(2);
        for b in 0..n {
            let y = -1.0 + (b as f64 + 0.5) * step;
            for c in 0..n {
                let x = -1.0 + (c as f64 + 0.5) * step;
                if x * x + y * y + z * z <= 1.0 {
                    counts[slab] += 1;
                }
            }
        }
    }
    let total: u64 = counts.iter().sum();
    let mix = DefocusMixture::default();
    let exact = [7.0 / 27.0, 13.0 / 27.0, 7.0 / 27.0];
    for m in 0..3 {
        let lattice = counts[m] as f64 / total as f64;
        assert!(
            (mix.weights()[m] - lattice).abs() < 2e-3,
            "slab {m}: code {} vs lattice {lattice}",
            mix.weights()[m]
        );
        assert!(
            (mix.weights()[m] - exact[m]).abs() < 1e-12,
            "slab {m}: code {} vs exact {}",
            mix.weights()[m],
            exact[m]
        );
    }
    let scales = [2.0 / 3.0, 1.0, 4.0 / 3.0];
    for (s, e) in mix.scales().iter().zip(scales) {
        assert!((s - e).abs() < 1e-12, "{s} vs {e}");
    }
}

/// Half-extents of the non-zero rows and columns of a kernel around its centre.
fn nonzero_band(k: &Kernel) -> (usize, usize) {
    let a = k.array();
    let c = a.nrows() / 2;
    let (mut hr, mut hc) = (0, 0);
    for ((i, j), v) in a.indexed_iter() {
        if *v != 0.0 {
            hr = hr.max(i.abs_diff(c));
            hc = hc.max(j.abs_diff(c));
        }
    }
    (2 * hr + 1, 2 * hc + 1)
}

#[test]
fn motion_band_holds_the_line_and_the_plan_holds_every_band() {
    // Ranges of flight angles, including ones across 0°, 90° and 180° and negative angles.
    let ranges = [
        [80.0, 100.0],
        [88.0, 92.0],
        [0.0, 180.0],
        [-10.0, 10.0],
        [25.0, 40.0],
        [170.0, 200.0],
        [90.0, 90.0],
        [-95.0, -85.0],
    ];
    for range in ranges {
        for kv_max in [0.0, 0.4, 3.0, 17.5, 40.0, 44.0, 120.0] {
            let (pr, pc) = max_motion_kernel_extent(kv_max, range, MotionModel::Line).unwrap();
            let n = max_motion_kernel_size(kv_max, MotionModel::Line).unwrap();
            assert!(pr % 2 == 1 && pc % 2 == 1 && pr <= n && pc <= n);
            for i in 0..=40 {
                let theta = range[0] + (range[1] - range[0]) * i as f64 / 40.0;
                for kv in [kv_max, 0.61 * kv_max, 0.0] {
                    let k = motion_kernel(kv, theta, MotionModel::Line).unwrap();
                    let (br, bc) = nonzero_band(&k);
                    let (er, ec) = motion_kernel_extent(kv, theta, MotionModel::Line).unwrap();
                    assert!(
                        br <= er && bc <= ec,
                        "kv {kv} θ {theta}: band {br}×{bc}, extent {er}×{ec}"
                    );
                    assert!(
                        er <= pr && ec <= pc,
                        "kv {kv} θ {theta}: extent {er}×{ec}, plan {pr}×{pc} for {range:?}"
                    );
                }
            }
        }
    }
    // A vertical 40-px line needs all its rows but a few columns; sideways the reverse.
    let (r, c) = max_motion_kernel_extent(40.0, [88.0, 92.0], MotionModel::Line).unwrap();
    assert_eq!((r, c), (43, 5));
    let (r, c) = max_motion_kernel_extent(40.0, [-2.0, 2.0], MotionModel::Line).unwrap();
    assert_eq!((r, c), (5, 43));
    // The literal wedge fills its square; a reversed or non-finite range is refused.
    let n = max_motion_kernel_size(35.0, MotionModel::Literal).unwrap();
    assert_eq!(
        max_motion_kernel_extent(35.0, [80.0, 100.0], MotionModel::Literal).unwrap(),
        (n, n)
    );
    // Absurd but finite angles answer at once, and a range of half a turn holds both peaks.
    let n40 = max_motion_kernel_size(40.0, MotionModel::Line).unwrap();
    for range in [
        [1e18, 1e18 + 1e3],
        [-1e300, 1e300],
        [1e300, 1e300],
        [3.0, 183.0],
    ] {
        let (r, c) = max_motion_kernel_extent(40.0, range, MotionModel::Line).unwrap();
        assert!(
            r <= n40 && c <= n40 && r % 2 == 1 && c % 2 == 1,
            "{range:?}"
        );
        if range[1] - range[0] >= 180.0 {
            assert_eq!((r, c), (n40, n40), "{range:?}");
        }
    }
    // 360° + 88° to 360° + 92° is the same direction as 88°–92°.
    assert_eq!(
        max_motion_kernel_extent(40.0, [448.0, 452.0], MotionModel::Line).unwrap(),
        (43, 5)
    );
    assert!(max_motion_kernel_extent(10.0, [100.0, 80.0], MotionModel::Line).is_err());
    assert!(max_motion_kernel_extent(10.0, [f64::NAN, 80.0], MotionModel::Line).is_err());
    assert!(max_motion_kernel_extent(10.0, [0.0, f64::INFINITY], MotionModel::Line).is_err());
}

/// Issue 24: an angle outside (−360°, 360°) is reduced exactly, so `theta = 1e20` (exactly
/// 280 mod 360) draws the same kernel as 280, and angles inside are untouched.
#[test]
fn huge_angles_reduce_exactly() {
    use dgmn_optics::{MotionModel, motion_kernel, reduce_degrees};
    assert_eq!(reduce_degrees(1e20), 280.0);
    assert_eq!(reduce_degrees(-1e20), 80.0);
    assert_eq!(reduce_degrees(725.0), 5.0);
    for t in [0.0, 90.0, 280.0, 359.75, -10.0, -359.5] {
        assert_eq!(reduce_degrees(t).to_bits(), f64::to_bits(t));
    }
    for model in [MotionModel::Line, MotionModel::Literal] {
        let a = motion_kernel(20.0, 1e20, model).unwrap();
        let b = motion_kernel(20.0, 280.0, model).unwrap();
        assert_eq!(a.array(), b.array(), "{model:?}");
        let c = motion_kernel(20.0, 280.0 + 360.0 * 7.0, model).unwrap();
        assert_eq!(c.array(), b.array(), "{model:?}");
    }
}
