//! The report of `granular validate`: `validate.json` (the claims) and `report.md` (a table per
//! group, then what is missing and how to make it).

use super::{number, tally, Claim, Status, Thesis};
use serde_json::{json, Value};

/// `validate.json`: the claims as a list, each with `claim`, `source`, `thesis`, `measured`
/// (null when missing) and `status`, and the group, unit, tolerance and evidence beside them.
pub fn to_json(claims: &[Claim]) -> Value {
    json!(claims)
}

fn thesis_text(t: &Thesis) -> String {
    match t {
        Thesis::Value(v) => number(*v),
        Thesis::Band([lo, hi]) => format!("{} - {}", number(*lo), number(*hi)),
    }
}

fn status_text(s: Status) -> &'static str {
    match s {
        Status::Pass => "pass",
        Status::Fail => "**fail**",
        Status::Missing => "missing",
    }
}

/// Table cells hold no '|' or line breaks.
fn cell(s: &str) -> String {
    s.replace('|', "/").replace('\n', " ")
}

/// `report.md`. `preamble` is the command's own lines (what it ran, where the results are);
/// `figures` the plots beside the report (file name, caption).
pub fn markdown(claims: &[Claim], preamble: &str, figures: &[(String, String)]) -> String {
    let (pass, fail, missing) = tally(claims);
    let mut md = format!(
        "# granular validate: the thesis's claims beside this project's results\n\n{preamble}\n\n\
         **{} claims: {pass} pass, {fail} fail, {missing} missing.** A claim is *missing* when its \
         result is not stored (never *pass*); the commands that make the missing ones are listed at the end. \
         Units as given; forces are those of the tool on the material.\n",
        claims.len()
    );
    let mut groups: Vec<&str> = Vec::new();
    for c in claims {
        if !groups.contains(&c.group.as_str()) {
            groups.push(&c.group);
        }
    }
    for g in groups {
        md += &format!(
            "\n## {g}\n\n| claim | source | thesis | measured | unit | check | status |\n|---|---|---|---|---|---|---|\n"
        );
        for c in claims.iter().filter(|c| c.group == g) {
            md += &format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                cell(&c.claim),
                c.source,
                thesis_text(&c.thesis),
                c.measured.map(number).unwrap_or_else(|| "-".into()),
                c.unit,
                cell(&c.tolerance),
                status_text(c.status)
            );
        }
    }
    if !figures.is_empty() {
        md += "\n## Figures\n\n";
        for (file, caption) in figures {
            md += &format!("![{caption}]({file})\n\n{caption}\n\n");
        }
    }
    md += "\n## Where each value came from\n\n";
    for c in claims.iter().filter(|c| c.status != Status::Missing) {
        md += &format!("- {}: {}\n", cell(&c.claim), c.evidence);
    }
    let mut todo: Vec<String> = claims
        .iter()
        .filter(|c| c.status == Status::Missing)
        .map(|c| c.evidence.clone())
        .collect();
    todo.sort();
    todo.dedup();
    if !todo.is_empty() {
        md += "\n## Missing results, and how to make them\n\n";
        for t in todo {
            md += &format!("- {t}\n");
        }
    }
    md
}
