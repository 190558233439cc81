//! DISTS against the DISTS_pytorch reference (fixtures/iqa/dists_goldens.json, written by
//! tools/iqa_goldens.py with the closed-form weights that `DistsWeights::closed_form` reproduces).

mod common;

use dgmn_iqa::{ConvPath, Dists, DistsWeights, IqaError, Metric};
use serde::Deserialize;

#[derive(Deserialize)]
struct Golden {
    name: String,
    dists_pytorch_f64: f64,
}

#[derive(Deserialize)]
struct Doc {
    cases: Vec<Golden>,
}

/// Every convolution path within 1e-6 of DISTS_pytorch (in f64) on every golden pair.
#[test]
fn dists_matches_dists_pytorch() {
    let text =
        std::fs::read_to_string(common::fixture("dists_goldens.json")).expect("dists goldens");
    let doc: Doc = serde_json::from_str(&text).unwrap();
    let images = common::cases();
    // Through the safetensors loader, as a user's weights file would come in.
    let bytes = DistsWeights::closed_form().to_safetensors();
    assert!(doc.cases.len() >= 5);
    for path in [ConvPath::Winograd, ConvPath::Winograd4, ConvPath::Im2col] {
        let dists = Dists::from_safetensors(&bytes)
            .unwrap()
            .with_conv_path(path);
        let worst = worst_error(&dists, &doc, &images);
        eprintln!("DISTS {path:?}: worst |rust - DISTS_pytorch| = {worst:e}");
    }
}

fn worst_error(dists: &Dists, doc: &Doc, images: &[common::Case]) -> f64 {
    let mut worst = 0f64;
    for g in &doc.cases {
        let case = images
            .iter()
            .find(|c| c.name == g.name)
            .expect("image of the golden");
        let (a, b) = case.images();
        let p = dists.prepare(&a).unwrap();
        let got = p.distance(&b).unwrap();
        let err = (got - g.dists_pytorch_f64).abs();
        worst = worst.max(err);
        assert!(
            err <= 1e-6,
            "{:?} {}: rust {got} DISTS_pytorch {} (err {err:e})",
            dists.conv_path(),
            g.name,
            g.dists_pytorch_f64
        );
    }
    worst
}

#[test]
fn malformed_weights_are_clear_errors() {
    let err = Dists::from_safetensors(b"not a safetensors file").unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, IqaError::Weights { .. }));
    assert!(msg.contains("export_dists_weights.py"), "{msg}");
    let missing = Dists::load(std::path::Path::new("/nonexistent/dists.safetensors")).unwrap_err();
    assert!(missing.to_string().contains("export_dists_weights.py"));
    // A valid safetensors file lacking a tensor names it.
    let empty = safetensors::serialize(
        Vec::<(String, safetensors::tensor::TensorView<'_>)>::new(),
        None,
    )
    .unwrap();
    let msg = Dists::from_safetensors(&empty).unwrap_err().to_string();
    assert!(msg.contains("features.0.weight"), "{msg}");
}
