//! The manifest: one CSV row per sample, and the joining of shard parts.
//!
//! A whole run writes `manifest.csv`; shard `K/M` writes
//! `manifest.part-K-of-M.csv` ([`part_file_name`]); `dgmn synth --merge`
//! joins the parts with [`merge_parts`] (rows sorted by index, duplicates and
//! gaps rejected, every part's header identical). The rows are rebuilt from
//! the deterministic sample plan, never accumulated during a run, so a
//! resumed run writes exactly the manifest an uninterrupted one would.

use crate::SynthError;
use crate::shard::Shard;

/// The manifest file of a whole (unsharded) dataset.
pub const MANIFEST_FILE: &str = "manifest.csv";

/// The manifest part written by shard `shard`: `manifest.part-K-of-M.csv`.
pub fn part_file_name(shard: Shard) -> String {
    format!("manifest.part-{}-of-{}.csv", shard.k(), shard.m())
}

/// The shard of a manifest part file name, if `name` is one.
pub fn parse_part_file_name(name: &str) -> Option<Shard> {
    let rest = name.strip_prefix("manifest.part-")?.strip_suffix(".csv")?;
    let (k, m) = rest.split_once("-of-")?;
    Shard::new(k.parse().ok()?, m.parse().ok()?).ok()
}

/// Quote one CSV field if it needs it (RFC 4180: commas, quotes, newlines).
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The index of a manifest row (its first field).
fn row_index(line: &str) -> Option<u64> {
    line.split(',').next()?.trim().parse().ok()
}

/// Join manifest parts (`(name, text)` pairs) into one manifest of
/// `expected_count` rows, sorted by index.
///
/// Every part must have the same header, every row a valid index below
/// `expected_count`, no index may appear twice and none may be missing.
pub fn merge_parts(parts: &[(String, String)], expected_count: u64) -> Result<String, SynthError> {
    if parts.is_empty() {
        return Err(SynthError::Merge("no manifest parts to merge".into()));
    }
    let mut header: Option<(&str, &str)> = None;
    let mut rows: Vec<(u64, &str, &str)> = Vec::new();
    for (name, text) in parts {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let h = lines
            .next()
            .ok_or_else(|| SynthError::Merge(format!("{name}: empty file (no header)")))?;
        match header {
            None => header = Some((name, h)),
            Some((first, h0)) if h0 != h => {
                return Err(SynthError::Merge(format!(
                    "{name}: header differs from {first}'s (parts of different datasets or versions?)"
                )));
            }
            Some(_) => {}
        }
        for (n, line) in lines.enumerate() {
            let idx = row_index(line).ok_or_else(|| {
                SynthError::Merge(format!(
                    "{name}, row {}: no sample index in the first column",
                    n + 1
                ))
            })?;
            if idx >= expected_count {
                return Err(SynthError::Merge(format!(
                    "{name}: index {idx} is outside the dataset (count = {expected_count})"
                )));
            }
            rows.push((idx, name, line));
        }
    }
    rows.sort_by_key(|r| r.0);
    for w in rows.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(SynthError::Merge(format!(
                "index {} appears twice ({} and {})",
                w[0].0, w[0].1, w[1].1
            )));
        }
    }
    if rows.len() as u64 != expected_count {
        let have: std::collections::HashSet<u64> = rows.iter().map(|r| r.0).collect();
        let missing: Vec<String> = (0..expected_count)
            .filter(|i| !have.contains(i))
            .take(10)
            .map(|i| i.to_string())
            .collect();
        return Err(SynthError::Merge(format!(
            "{} of {expected_count} samples are missing from the parts (first: {}); \
             finish the shards that own them, then merge again",
            expected_count - rows.len() as u64,
            missing.join(", ")
        )));
    }
    let (_, h) = header.expect("at least one part");
    let mut out =
        String::with_capacity(rows.iter().map(|r| r.2.len() + 1).sum::<usize>() + h.len() + 1);
    out.push_str(h);
    out.push('\n');
    for (_, _, line) in rows {
        out.push_str(line);
        out.push('\n');
    }
    Ok(out)
}

/// Split one manifest line into its fields (RFC 4180 quotes, as [`csv_field`] writes them),
/// read by the `csv` crate. A line that is not valid CSV (an unterminated quote is read to the
/// line's end, as `csv` does) still gives its fields; an empty line gives one empty field.
pub fn split_csv(line: &str) -> Vec<String> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(line.as_bytes());
    let mut record = csv::StringRecord::new();
    match reader.read_record(&mut record) {
        Ok(true) => record.iter().map(str::to_owned).collect(),
        _ => vec![String::new()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(name: &str, rows: &[u64]) -> (String, String) {
        let mut t = String::from("index,x\n");
        for r in rows {
            t.push_str(&format!("{r},v{r}\n"));
        }
        (name.to_string(), t)
    }

    #[test]
    fn part_names_round_trip() {
        let s = Shard::new(3, 7).unwrap();
        assert_eq!(part_file_name(s), "manifest.part-3-of-7.csv");
        assert_eq!(parse_part_file_name(&part_file_name(s)), Some(s));
        assert_eq!(parse_part_file_name("manifest.csv"), None);
        assert_eq!(parse_part_file_name("manifest.part-3-of-2.csv"), None);
    }

    #[test]
    fn merges_sorted_and_rejects_gaps_duplicates_headers() {
        let a = part("a", &[0, 2, 4]);
        let b = part("b", &[1, 3]);
        let m = merge_parts(&[a.clone(), b.clone()], 5).unwrap();
        assert_eq!(m, "index,x\n0,v0\n1,v1\n2,v2\n3,v3\n4,v4\n");
        assert!(
            merge_parts(std::slice::from_ref(&a), 5)
                .unwrap_err()
                .to_string()
                .contains("missing")
        );
        let dup = part("c", &[3]);
        let e = merge_parts(&[a.clone(), b.clone(), dup], 5).unwrap_err();
        assert!(e.to_string().contains("twice"), "{e}");
        let other = ("d".to_string(), "index,y\n1,q\n3,q\n".to_string());
        assert!(
            merge_parts(&[a.clone(), other], 5)
                .unwrap_err()
                .to_string()
                .contains("header")
        );
        assert!(
            merge_parts(&[a, b], 4)
                .unwrap_err()
                .to_string()
                .contains("outside")
        );
        assert!(merge_parts(&[], 1).is_err());
    }

    #[test]
    fn csv_quoting() {
        assert_eq!(csv_field("abc"), "abc");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("a\"b"), "\"a\"\"b\"");
    }

    #[test]
    fn rows_written_by_csv_field_split_back() {
        let fields = [
            "12",
            "a,b",
            "say \"hi\"",
            "",
            "tail,\"x\",y",
            "/path/with space.png",
        ];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        assert_eq!(split_csv(&line.join(",")), fields);
        assert_eq!(split_csv(""), [""]);
        assert_eq!(split_csv("1,,3"), ["1", "", "3"]);
    }
}
