//! Small output helpers shared by the studies: atomic file writes, the
//! paper's published table, Markdown/CSV grids.

use crate::error::{ExpError, Result};
use crate::format::parse_sci;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` through a temporary file in the same directory
/// and a rename, so a reader never sees a half-written table or figure.
///
/// # Errors
/// [`ExpError::Io`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(|e| ExpError::io(dir, e))?;
    }
    let tmp = tmp_path(path);
    std::fs::write(&tmp, bytes).map_err(|e| ExpError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| ExpError::io(path, e))
}

fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// A published table: `(function, metric) → (algorithm label → value)`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PaperTable {
    /// Algorithm labels in column order (e.g. `MISABO`).
    pub algos: Vec<String>,
    values: BTreeMap<(String, String), BTreeMap<String, f64>>,
}

impl PaperTable {
    /// Parse the CSV of `fixtures/paper/table2.csv`: `#` comment lines, a
    /// header `function,metric,<algo>...`, then one row per function and
    /// metric.
    ///
    /// # Errors
    /// [`ExpError::Fixture`] naming the line.
    pub fn parse(path: &Path, text: &str) -> Result<Self> {
        let err = |line: usize, m: String| ExpError::Fixture {
            path: path.to_path_buf(),
            message: format!("line {line}: {m}"),
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (hl, header) = lines.next().ok_or_else(|| err(0, "no header".into()))?;
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        if cols.len() < 3 || cols[0] != "function" || cols[1] != "metric" {
            return Err(err(
                hl + 1,
                "header must be function,metric,<algo>...".into(),
            ));
        }
        let algos: Vec<String> = cols[2..].iter().map(|s| s.to_string()).collect();
        let mut values = BTreeMap::new();
        for (i, l) in lines {
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            if cells.len() != cols.len() {
                return Err(err(
                    i + 1,
                    format!("{} cells, expected {}", cells.len(), cols.len()),
                ));
            }
            let mut row = BTreeMap::new();
            for (a, c) in algos.iter().zip(&cells[2..]) {
                let v = parse_sci(c).ok_or_else(|| err(i + 1, format!("not a number: `{c}`")))?;
                row.insert(a.clone(), v);
            }
            values.insert((cells[0].to_string(), cells[1].to_string()), row);
        }
        Ok(Self { algos, values })
    }

    /// Read and parse a CSV file.
    ///
    /// # Errors
    /// [`ExpError::Io`] or [`ExpError::Fixture`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
        Self::parse(path, &text)
    }

    /// The published value for a function, metric and algorithm label
    /// (labels compare case-insensitively).
    pub fn get(&self, function: &str, metric: &str, algo: &str) -> Option<f64> {
        let row = self
            .values
            .get(&(function.to_string(), metric.to_string()))?;
        row.iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(algo))
            .map(|(_, &v)| v)
    }

    /// Whether the table has a column for this algorithm label.
    pub fn has_algo(&self, algo: &str) -> bool {
        self.algos.iter().any(|a| a.eq_ignore_ascii_case(algo))
    }
}

/// A rectangular grid of strings rendered as Markdown or CSV.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Grid {
    /// Column headers.
    pub header: Vec<String>,
    /// Rows (each as long as the header).
    pub rows: Vec<Vec<String>>,
}

impl Grid {
    /// A Markdown pipe table.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        s.push_str(&line(&self.header));
        s.push_str(&format!(
            "|{}\n",
            self.header.iter().map(|_| "---|").collect::<String>()
        ));
        for r in &self.rows {
            s.push_str(&line(r));
        }
        s
    }

    /// CSV (cells containing a comma or quote are quoted).
    pub fn csv(&self) -> String {
        let cell = |c: &String| {
            if c.contains([',', '"', '\n']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        };
        let mut s = String::new();
        for r in std::iter::once(&self.header).chain(&self.rows) {
            s.push_str(&r.iter().map(cell).collect::<Vec<_>>().join(","));
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_fixture_parses_completely() {
        let p = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/paper/table2.csv"
        ));
        let t = PaperTable::load(p).unwrap();
        assert_eq!(t.algos, ["MISABO", "SABO", "SCA", "SFO"]);
        for f in 1..=8 {
            for m in ["mean", "std", "best", "worst"] {
                for a in &t.algos {
                    assert!(t.get(&format!("F{f}"), m, a).is_some(), "F{f} {m} {a}");
                }
            }
        }
        assert_eq!(t.get("F1", "mean", "sabo"), Some(8.50e-201));
        assert_eq!(t.get("F8", "worst", "SCA"), Some(1.43e2));
        assert_eq!(t.get("F6", "mean", "MISABO"), Some(4.44e-16));
    }

    #[test]
    fn bad_fixture_is_a_typed_error() {
        let p = Path::new("x.csv");
        assert!(matches!(
            PaperTable::parse(p, "function,metric,A\nF1,mean,abc\n"),
            Err(ExpError::Fixture { .. })
        ));
    }

    #[test]
    fn grid_renders() {
        let g = Grid {
            header: vec!["a".into(), "b".into()],
            rows: vec![vec!["1".into(), "x,y".into()]],
        };
        assert_eq!(g.csv(), "a,b\n1,\"x,y\"\n");
        assert!(g.markdown().starts_with("| a | b |\n|---|---|\n"));
    }
}
