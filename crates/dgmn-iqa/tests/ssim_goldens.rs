//! SSIM against scikit-image and MS-SSIM against pytorch_msssim and a NumPy port of TensorFlow's
//! formula (fixtures/iqa/ssim_goldens.json, written by tools/iqa_goldens.py).

mod common;

use dgmn_iqa::{Metric, MsSsim, Ssim, ms_ssim, ssim};

#[test]
fn ssim_matches_scikit_image() {
    let cases = common::cases();
    assert!(cases.len() >= 5);
    for case in &cases {
        let (a, b) = case.images();
        let got = ssim(&a, &b).unwrap();
        let err = (got - case.ssim_skimage).abs();
        assert!(
            err < 1e-6,
            "{}: rust {got} skimage {} (err {err:e})",
            case.name,
            case.ssim_skimage
        );
        // The prepared form gives the same value in distance orientation.
        let d = Ssim.prepare(&a).unwrap().distance(&b).unwrap();
        assert!((1.0 - d - got).abs() < 1e-12);
    }
}

#[test]
fn ms_ssim_matches_references() {
    let mut checked_pytorch = 0;
    for case in &common::cases() {
        let (a, b) = case.images();
        let got = ms_ssim(&a, &b).unwrap();
        let err = (got - case.ms_ssim_tf_numpy).abs();
        assert!(
            err < 1e-6,
            "{}: rust {got} numpy-tf {} (err {err:e})",
            case.name,
            case.ms_ssim_tf_numpy
        );
        if let Some(pt) = case.ms_ssim_pytorch_msssim {
            assert!(
                (got - pt).abs() < 1e-6,
                "{}: rust {got} pytorch_msssim {pt}",
                case.name
            );
            checked_pytorch += 1;
        }
        let d = MsSsim.prepare(&a).unwrap().distance(&b).unwrap();
        assert!((1.0 - d - got).abs() < 1e-12);
        assert_eq!(
            dgmn_iqa::ms_ssim::scales_for(case.rows, case.cols),
            case.ms_ssim_scales
        );
    }
    assert!(checked_pytorch >= 1);
}
