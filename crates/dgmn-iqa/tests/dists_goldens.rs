//! DISTS against the DISTS_pytorch reference (fixtures/iqa/dists_goldens.json, written by
//! tools/iqa_goldens.py with the closed-form weights that `DistsWeights::closed_form` reproduces).

mod common;

use dgmn_iqa::{Dists, DistsWeights, IqaError, Metric};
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

#[test]
fn dists_matches_dists_pytorch() {
    let text =
        std::fs::read_to_string(common::fixture("dists_goldens.json")).expect("dists goldens");
    let doc: Doc = serde_json::from_str(&text).unwrap();
    let images = common::cases();
    // Through the safetensors loader, as a user's weights file would come in.
    let bytes = DistsWeights::closed_form().to_safetensors();
    let dists = Dists::from_safetensors(&bytes).unwrap();
    assert!(doc.cases.len() >= 5);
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
            err < 1e-5,
            "{}: rust {got} DISTS_pytorch {} (err {err:e})",
            g.name,
            g.dists_pytorch_f64
        );
    }
    eprintln!("DISTS worst |rust - DISTS_pytorch| = {worst:e}");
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
