//! `KEY=VALUE` overrides of a scenario's keys (the CLI's `--set`, a sweep's parameters), applied
//! to the text so that every override is checked like the file's own keys.

/// Applies `KEY=VALUE` overrides (the CLI's `--set`, a sweep's parameters) to a scenario's text,
/// so that a run records exactly what it ran and every override is checked like the file's own
/// keys. KEY is a dotted path of tables; an array of tables takes an index or the entry's name
/// (`stages[1].steps`, `materials[corn].friction`, `particles[0].radius.min`); VALUE is a TOML
/// value (`3`, `0.5`, `[0.0, -9.81]`, `"rain"`) or else a bare string (`gpu`).
pub fn with_overrides(text: &str, overrides: &[String]) -> Result<String, String> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        format!("the scenario is not valid TOML: {}", e.message())
    })?;
    for o in overrides {
        let (key, value) = o
            .split_once('=')
            .ok_or_else(|| format!("--set {o} is invalid: expected KEY=VALUE"))?;
        let (key, value) = (key.trim(), value.trim());
        let value: toml_edit::Value = value
            .parse()
            .unwrap_or_else(|_| toml_edit::Value::from(value));
        set_key(doc.as_table_mut(), key, value).map_err(|e| format!("--set {o}: {e}"))?;
    }
    Ok(doc.to_string())
}

/// One segment of an override's key: a name with an optional `[index or name]`.
fn key_segment(segment: &str) -> Result<(&str, Option<&str>), String> {
    match segment.split_once('[') {
        None => Ok((segment, None)),
        Some((name, rest)) => match rest.strip_suffix(']') {
            Some(entry) if !name.is_empty() && !entry.is_empty() => Ok((name, Some(entry))),
            _ => Err(format!(
                "\"{segment}\" is invalid: expected NAME or NAME[INDEX]"
            )),
        },
    }
}

fn set_key(
    table: &mut dyn toml_edit::TableLike,
    key: &str,
    value: toml_edit::Value,
) -> Result<(), String> {
    let (head, tail) = match key.split_once('.') {
        Some((h, t)) => (h, Some(t)),
        None => (key, None),
    };
    let (name, entry) = key_segment(head)?;
    match (entry, tail) {
        (None, None) => {
            table.insert(name, toml_edit::Item::Value(value));
            Ok(())
        }
        (None, Some(tail)) => {
            if table.get(name).is_none() {
                table.insert(name, toml_edit::Item::Table(toml_edit::Table::new()));
            }
            let inner = table
                .get_mut(name)
                .and_then(|i| i.as_table_like_mut())
                .ok_or_else(|| format!("{name} is not a table"))?;
            set_key(inner, tail, value)
        }
        (Some(_), None) => Err(format!(
            "{head} names an entry of [[{name}]]: expected a key inside it, e.g. {head}.KEY"
        )),
        (Some(entry), Some(tail)) => {
            let entries = table
                .get_mut(name)
                .and_then(|i| i.as_array_of_tables_mut())
                .ok_or_else(|| format!("the scenario has no [[{name}]] entries"))?;
            let count = entries.len();
            let index = match entry.parse::<usize>() {
                Ok(k) => k,
                Err(_) => entries
                    .iter()
                    .position(|t| t.get("name").and_then(|n| n.as_str()) == Some(entry))
                    .ok_or_else(|| format!("no [[{name}]] entry is named \"{entry}\""))?,
            };
            let t = entries.get_mut(index).ok_or_else(|| {
                format!(
                    "{name}[{index}] is out of range: the scenario has {count} [[{name}]] entries"
                )
            })?;
            set_key(t, tail, value)
        }
    }
}
