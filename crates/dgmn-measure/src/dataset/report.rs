//! Tables of a [`DatasetComparison`] as text (for a terminal) and Markdown (for a report file).

use std::fmt::Write;

use super::{AucPooling, ClassifierComparison, DatasetComparison, StatisticComparison, Summary};

/// `v` with three significant digits (plain notation from 1e-3 to 1e5, scientific outside).
fn num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

fn opt(v: Option<f64>) -> String {
    v.map_or("–".into(), num)
}

fn p_value(v: Option<f64>) -> String {
    match v {
        None => "–".into(),
        Some(p) if p < 1e-3 => format!("{p:.1e}"),
        Some(p) => format!("{p:.3}"),
    }
}

fn summary(s: &Summary) -> String {
    format!(
        "{} / {} / {} ({})",
        opt(s.p5),
        opt(s.median),
        opt(s.p95),
        s.n
    )
}

fn in_range(s: &StatisticComparison) -> &'static str {
    match s.median_in_range {
        Some(true) => "yes",
        Some(false) => "NO",
        None => "–",
    }
}

fn floor(t: &ClassifierComparison) -> String {
    t.floor
        .as_ref()
        .map_or("–".into(), |f| format!("{:.2} ± {:.2}", f.mean, f.sd))
}

fn signed(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:+.2}"))
}

impl DatasetComparison {
    /// The two tables as fixed-width text: per statistic (photos' and samples' p5 / median /
    /// p95 (n), KS D and p, whether the samples' median is in the photos' p5–p95), and per feature
    /// set × classifier (AUC, p, floor ± spread, AUC − floor, the counts).
    pub fn text_tables(&self) -> String {
        let mut out = String::new();
        let stat_rows: Vec<[String; 6]> = self
            .statistics
            .iter()
            .map(|s| {
                [
                    s.statistic.clone(),
                    summary(&s.photos),
                    summary(&s.samples),
                    opt(s.ks_statistic),
                    p_value(s.ks_p_value),
                    in_range(s).to_string(),
                ]
            })
            .collect();
        let head = [
            "statistic".to_string(),
            "photos p5 / median / p95 (n)".into(),
            "samples p5 / median / p95 (n)".into(),
            "KS D".into(),
            "KS p".into(),
            "in range?".into(),
        ];
        table(&mut out, &head, &stat_rows);
        out.push('\n');
        let test_rows: Vec<[String; 6]> = self
            .tests
            .iter()
            .map(|t| {
                [
                    format!("{} × {}", t.feature_set.name(), t.classifier.name()),
                    t.auc.map_or("–".into(), |a| format!("{a:.3}")),
                    p_value(t.p_value),
                    floor(t),
                    signed(t.excess),
                    format!("{}/{}", t.photos, t.samples),
                ]
            })
            .collect();
        let head = [
            "features × classifier".to_string(),
            "AUC".into(),
            "p".into(),
            "floor ± sd".into(),
            "AUC − floor".into(),
            "photos/samples".into(),
        ];
        table(&mut out, &head, &test_rows);
        out
    }

    /// A Markdown report: the inputs, both tables, the notes, the images left out and how the
    /// numbers were made. `title` heads it.
    pub fn to_markdown(&self, title: &str) -> String {
        let mut md = String::new();
        let o = &self.options;
        let _ = writeln!(md, "# {title}\n");
        let _ = writeln!(
            md,
            "Photos: {} image(s) → {} crop(s) of {}×{} px, {} usable, {} group(s). Samples: {} \
             image(s), {} measured, {} usable.\n",
            self.photos.inputs,
            self.photos.measured,
            self.crop_size[1],
            self.crop_size[0],
            self.photos.usable,
            self.photos.groups,
            self.samples.inputs,
            self.samples.measured,
            self.samples.usable,
        );
        let _ = writeln!(md, "## Scene statistics\n");
        let _ = writeln!(
            md,
            "| statistic | photos p5 | median | p95 | n | samples p5 | median | p95 | n | KS D | KS p | samples' median in photos' p5–p95 |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for s in &self.statistics {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                s.statistic,
                opt(s.photos.p5),
                opt(s.photos.median),
                opt(s.photos.p95),
                s.photos.n,
                opt(s.samples.p5),
                opt(s.samples.median),
                opt(s.samples.p95),
                s.samples.n,
                opt(s.ks_statistic),
                p_value(s.ks_p_value),
                in_range(s)
            );
        }
        let _ = writeln!(md, "\n## Classifiers (samples against photos)\n");
        let _ = writeln!(
            md,
            "AUC {}: {}.\n",
            self.options.auc_pooling.name(),
            match self.options.auc_pooling {
                AucPooling::WithinFold => {
                    "over the pairs (photo, sample) that share a test fold, both scored by one model"
                }
                AucPooling::Pooled => {
                    "of every fold's scores pooled (below 0.5 with few groups even where nothing differs)"
                }
            }
        );
        let _ = writeln!(
            md,
            "| features | classifier | AUC | p | real-vs-real floor (mean ± sd) | floor min–max | AUC − floor | photos / samples (photo groups) |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for t in &self.tests {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} / {} ({}) |",
                t.feature_set.name(),
                t.classifier.name(),
                t.auc.map_or("–".into(), |a| format!("{a:.3}")),
                p_value(t.p_value),
                floor(t),
                t.floor
                    .as_ref()
                    .map_or("–".into(), |f| format!("{:.2}–{:.2}", f.min, f.max)),
                signed(t.excess),
                t.photos,
                t.samples,
                t.photo_groups
            );
        }
        let notes: Vec<String> = self
            .tests
            .iter()
            .flat_map(|t| {
                t.notes.iter().map(move |n| {
                    format!("{} × {}: {n}", t.feature_set.name(), t.classifier.name())
                })
            })
            .collect();
        if !notes.is_empty() {
            let _ = writeln!(md, "\nNotes:\n");
            for n in notes {
                let _ = writeln!(md, "* {n}");
            }
        }
        if !self.unmeasured.is_empty() {
            let _ = writeln!(md, "\nNot measured on some images:\n");
            for u in &self.unmeasured {
                let _ = writeln!(
                    md,
                    "* {} `{}`: {}: {}",
                    u.side, u.name, u.what.statistic, u.what.reason
                );
            }
        }
        if !self.skipped.is_empty() {
            let _ = writeln!(md, "\n## Left out\n");
            for s in &self.skipped {
                let _ = writeln!(md, "* {} `{}`: {}", s.side, s.name, s.reason);
            }
        }
        let _ = writeln!(md, "\n## Method\n");
        let _ = writeln!(
            md,
            "AUC: out-of-fold ROC AUC of a classifier telling samples (positive) from photos, \
             cross-validation grouped so that no group (a photo's source frame; each sample is \
             its own) is in training and test at once: {} folds, {} repeats, p-value from {} \
             permutations of whole groups' labels; logistic regression (C = {}) on standardised \
             features, random forest of {} trees. Floor: the same cross-validation on the photos \
             alone, split by group into two halves ({} seeded splits): the AUC that differences \
             between frames alone give; AUC − floor is what the samples add. With few groups, scores \
             pooled over folds whose training sets lean to one class pull AUCs below 0.5 (the \
             floor shows how far): read AUC − floor with the floor's spread. KS p-values count a \
             frame's crops as independent; trust the grouped classifier p-values for \
             significance. Photo frames are cut into {} crops around the main drop (shift \
             ±S/8). Seed {}.",
            o.folds,
            o.repeats,
            o.permutations,
            o.logistic_c,
            o.trees,
            o.floor_splits,
            o.crops_per_frame,
            o.seed
        );
        md
    }
}

/// Appends a fixed-width table (columns padded to their widest cell, by characters).
fn table<const N: usize>(out: &mut String, head: &[String; N], rows: &[[String; N]]) {
    let mut w = [0usize; N];
    for r in std::iter::once(head).chain(rows.iter()) {
        for (k, c) in r.iter().enumerate() {
            w[k] = w[k].max(c.chars().count());
        }
    }
    let line = |out: &mut String, r: &[String; N]| {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let pad = w[k] - c.chars().count();
                format!("{c}{}", " ".repeat(pad))
            })
            .collect();
        let _ = writeln!(out, "{}", cells.join(" | ").trim_end());
    };
    line(out, head);
    let rule: Vec<String> = w.iter().map(|&n| "-".repeat(n)).collect();
    let _ = writeln!(out, "{}", rule.join("-+-"));
    for r in rows {
        line(out, r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_have_three_significant_digits() {
        assert_eq!(num(0.123456), "0.123");
        assert_eq!(num(12.345), "12.3");
        assert_eq!(num(0.0012345), "0.00123");
        assert_eq!(num(123456.0), "1.23e5");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-1.5), "-1.50");
    }
}
