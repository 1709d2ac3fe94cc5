//! Reading stored results: a calibration report's `calibration.json`, a run directory's
//! `summary.json`, `analysis/summary.json`, its CSV files and its scenario. Every failure is a
//! sentence naming the file, which the claim reports as why it is missing.

use crate::scenario::{self, Scenario};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A JSON file.
pub fn json(path: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))
}

/// The number at a '/'-separated key path of a JSON value.
pub fn number_at(v: &Value, path: &str, file: &Path) -> Result<f64, String> {
    let mut cur = v;
    for k in path.split('/') {
        cur = cur
            .get(k)
            .ok_or_else(|| format!("{}: no {path}", file.display()))?;
    }
    cur.as_f64()
        .ok_or_else(|| format!("{}: {path} is not a number", file.display()))
}

/// A CSV file of numbers with a header line: its columns by name. An empty cell is NaN.
#[derive(Debug, Clone)]
pub struct Table {
    /// The file it was read from.
    pub file: PathBuf,
    /// The header.
    pub names: Vec<String>,
    /// The rows.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Reads `path`.
    pub fn read(path: &Path) -> Result<Table, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lines = text.lines();
        let names: Vec<String> = lines
            .next()
            .ok_or_else(|| format!("{}: empty", path.display()))?
            .split(',')
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for (k, line) in lines.enumerate() {
            let row: Vec<f64> = line
                .split(',')
                .map(|c| {
                    if c.is_empty() {
                        Ok(f64::NAN)
                    } else {
                        c.parse::<f64>().map_err(|_| {
                            format!("{}: row {}: {c:?} is not a number", path.display(), k + 2)
                        })
                    }
                })
                .collect::<Result<_, _>>()?;
            if row.len() != names.len() {
                return Err(format!(
                    "{}: row {} has {} cells, the header {}",
                    path.display(),
                    k + 2,
                    row.len(),
                    names.len()
                ));
            }
            rows.push(row);
        }
        Ok(Table {
            file: path.to_path_buf(),
            names,
            rows,
        })
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Result<Vec<f64>, String> {
        let k = self
            .names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("{}: no column {name}", self.file.display()))?;
        Ok(self.rows.iter().map(|r| r[k]).collect())
    }
}

/// A finished run directory of a thesis case.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The directory.
    pub dir: PathBuf,
    /// Its `summary.json`.
    pub summary: Value,
    /// Its `analysis/summary.json`.
    pub analysis: Value,
    /// Its scenario (`scenario.toml`).
    pub scenario: Scenario,
}

impl RunDir {
    /// Opens `dir`: a run that finished, with its analysis written.
    pub fn open(dir: &Path) -> Result<RunDir, String> {
        let summary_file = dir.join("summary.json");
        if !summary_file.is_file() {
            return Err(format!("no run in {}", dir.display()));
        }
        let summary = json(&summary_file)?;
        if summary.get("complete").and_then(Value::as_bool) != Some(true) {
            return Err(format!(
                "{}: the run has not finished (resume it with granular resume)",
                dir.display()
            ));
        }
        let analysis = json(&dir.join("analysis").join("summary.json"))?;
        let file = dir.join("scenario.toml");
        let text =
            std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        let scenario = scenario::parse(&file.display().to_string(), &text)
            .map_err(|e| format!("{}: {e}", file.display()))?;
        Ok(RunDir {
            dir: dir.to_path_buf(),
            summary,
            analysis,
            scenario,
        })
    }

    /// A number of the analysis summary.
    pub fn analysed(&self, path: &str) -> Result<f64, String> {
        number_at(
            &self.analysis,
            path,
            &self.dir.join("analysis").join("summary.json"),
        )
    }

    /// A CSV file of the analysis.
    pub fn analysis_table(&self, name: &str) -> Result<Table, String> {
        Table::read(&self.dir.join("analysis").join(name))
    }

    /// The run's series.
    pub fn series(&self) -> Result<Table, String> {
        Table::read(&self.dir.join("series.csv"))
    }

    /// The run directory as the report names it.
    pub fn name(&self) -> String {
        self.dir.display().to_string()
    }
}
