//! The area under the ROC curve.

use super::{Result, TwoSampleError, check_labels};

/// The area under the ROC curve of `scores` for the positive class `labels[i] == true`, in its
/// Mann–Whitney form: the probability that a random positive scores above a random negative,
/// ties counting one half, `(R₊ − n₊(n₊+1)/2) / (n₊ n₋)` with `R₊` the positives' mid-rank sum.
/// Equal to `sklearn.metrics.roc_auc_score(labels, scores)` (which integrates the ROC curve
/// with the trapezoidal rule, the same number) up to rounding.
///
/// Errors: lengths that differ, no scores, a NaN score (by index), or labels of one class only.
/// Infinite scores are ordinary values.
pub fn roc_auc(scores: &[f64], labels: &[bool]) -> Result<f64> {
    if scores.is_empty() {
        return Err(TwoSampleError::Empty { what: "scores" });
    }
    let (pos, neg) = check_labels(labels, scores.len(), "roc_auc labels")?;
    if let Some((index, &value)) = scores.iter().enumerate().find(|(_, s)| s.is_nan()) {
        return Err(TwoSampleError::NonFinite {
            what: "scores",
            index,
            value,
        });
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&i, &j| scores[i].partial_cmp(&scores[j]).expect("no NaN"));
    // Walk the tie blocks: each positive in a block of t values at ranks r+1..r+t gets the
    // mid-rank r + (t+1)/2. Counting in integers of half-ranks keeps the sum exact.
    let mut twice_rank_sum: u128 = 0;
    let mut start = 0;
    while start < order.len() {
        let v = scores[order[start]];
        let mut end = start + 1;
        while end < order.len() && scores[order[end]] == v {
            end += 1;
        }
        let p = order[start..end].iter().filter(|&&i| labels[i]).count() as u128;
        // Twice the mid-rank: (start + 1) + end.
        twice_rank_sum += p * (start as u128 + 1 + end as u128);
        start = end;
    }
    let (pos, neg) = (pos as u128, neg as u128);
    // U = R₊ − n₊(n₊+1)/2, and 2U is an integer.
    let twice_u = twice_rank_sum - pos * (pos + 1);
    Ok(twice_u as f64 / (2.0 * pos as f64 * neg as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_reversed_and_tied() {
        let l = [false, false, true, true];
        assert_eq!(roc_auc(&[0.1, 0.2, 0.3, 0.4], &l).unwrap(), 1.0);
        assert_eq!(roc_auc(&[0.4, 0.3, 0.2, 0.1], &l).unwrap(), 0.0);
        assert_eq!(roc_auc(&[1.0; 4], &l).unwrap(), 0.5);
        // One positive–negative pair tied out of four: (3 + 0.5) / 4.
        assert_eq!(roc_auc(&[0.1, 0.3, 0.3, 0.4], &l).unwrap(), 0.875);
    }

    #[test]
    fn errors() {
        assert!(matches!(
            roc_auc(&[0.1, 0.2], &[true, true]),
            Err(TwoSampleError::OneClass { label: true, .. })
        ));
        assert!(matches!(
            roc_auc(&[0.1], &[true, false]),
            Err(TwoSampleError::LengthMismatch { .. })
        ));
        assert!(matches!(
            roc_auc(&[0.1, f64::NAN], &[true, false]),
            Err(TwoSampleError::NonFinite {
                what: "scores",
                index: 1,
                ..
            })
        ));
    }
}
