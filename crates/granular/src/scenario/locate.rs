//! Key paths (`walls[0].servo.axis`), located errors (`FILE:LINE:COL: key: ...`) and the spans
//! they are found at: validation names a key and `locate` finds it in the text; serde's errors
//! carry a span and `path_at` finds their key.

use super::*;

/// One step of a key path (`materials[1].density`).
#[derive(Debug, Clone, PartialEq)]
pub enum Seg {
    /// A key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// A key path.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KeyPath(pub Vec<Seg>);

impl KeyPath {
    /// `self.key`.
    pub fn k(&self, key: &str) -> KeyPath {
        let mut p = self.clone();
        p.0.push(Seg::Key(key.to_string()));
        p
    }
    /// `self[i]`.
    pub fn i(&self, i: usize) -> KeyPath {
        let mut p = self.clone();
        p.0.push(Seg::Index(i));
        p
    }
}

/// A path from the root: `root("materials").i(0).k("density")`.
pub fn root(key: &str) -> KeyPath {
    KeyPath::default().k(key)
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (n, s) in self.0.iter().enumerate() {
            match s {
                Seg::Key(k) if n == 0 => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// A located error in a scenario file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// File name as given.
    pub file: String,
    /// 1-based line (0 when unknown).
    pub line: usize,
    /// 1-based column (0 when unknown).
    pub col: usize,
    /// What is wrong and what is expected.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.col, self.message
            )
        } else {
            write!(f, "{}: {}", self.file, self.message)
        }
    }
}

/// 1-based line and column (in characters) of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let mut off = offset;
    while !text.is_char_boundary(off) {
        off -= 1;
    }
    let before = &text[..off];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map(|p| p + 1).unwrap_or(0);
    (line, before[start..].chars().count() + 1)
}

/// The byte span of the deepest part of `path` found in the text (the key itself when present,
/// else the closest enclosing table or array element).
pub fn locate(text: &str, path: &KeyPath) -> Option<std::ops::Range<usize>> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    locate_in_table(doc.as_table(), &path.0, None)
}

/// The path of the deepest key or value whose span holds byte `at` (the key of a serde error,
/// which has a span only); None when the text does not parse or `at` is outside every key.
pub fn path_at(text: &str, at: usize) -> Option<KeyPath> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    path_in_table(doc.as_table(), at, &KeyPath::default())
}

fn holds(span: Option<std::ops::Range<usize>>, at: usize) -> bool {
    span.is_some_and(|s| s.contains(&at))
}

fn path_in_table(t: &toml_edit::Table, at: usize, here: &KeyPath) -> Option<KeyPath> {
    for (name, _) in t.iter() {
        let Some((key, item)) = t.get_key_value(name) else {
            continue;
        };
        let path = here.k(name);
        let found = match item {
            toml_edit::Item::Value(v) => path_in_value(v, at, &path),
            toml_edit::Item::Table(t2) => {
                path_in_table(t2, at, &path).or_else(|| holds(t2.span(), at).then(|| path.clone()))
            }
            toml_edit::Item::ArrayOfTables(a) => a.iter().enumerate().find_map(|(i, t2)| {
                let element = path.i(i);
                path_in_table(t2, at, &element).or_else(|| holds(t2.span(), at).then_some(element))
            }),
            toml_edit::Item::None => None,
        };
        if found.is_some() {
            return found;
        }
        if holds(key.span(), at) {
            return Some(path);
        }
    }
    None
}

fn path_in_value(v: &toml_edit::Value, at: usize, here: &KeyPath) -> Option<KeyPath> {
    let inner = match v {
        toml_edit::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, e)| path_in_value(e, at, &here.i(i))),
        toml_edit::Value::InlineTable(t) => t.iter().find_map(|(name, _)| {
            let (key, e) = t.get_key_value(name)?;
            let path = here.k(name);
            e.as_value()
                .and_then(|e| path_in_value(e, at, &path))
                .or_else(|| holds(key.span(), at).then_some(path))
        }),
        _ => None,
    };
    inner.or_else(|| holds(v.span(), at).then(|| here.clone()))
}

fn locate_in_table(
    t: &toml_edit::Table,
    rest: &[Seg],
    best: Option<std::ops::Range<usize>>,
) -> Option<std::ops::Range<usize>> {
    let Some((first, tail)) = rest.split_first() else {
        return best;
    };
    let Seg::Key(k) = first else {
        return best;
    };
    let Some((key, it)) = t.get_key_value(k) else {
        return best;
    };
    let best = key.span().or(best);
    if tail.is_empty() {
        return best;
    }
    // Build a throwaway document path for the nested item.
    match it {
        toml_edit::Item::ArrayOfTables(a) => {
            if let Some(Seg::Index(i)) = tail.first() {
                if let Some(t2) = a.get(*i) {
                    let b2 = t2.span().or(best);
                    return locate_in_table(t2, &tail[1..], b2);
                }
            }
            best
        }
        toml_edit::Item::Table(t2) => locate_in_table(t2, tail, best),
        toml_edit::Item::Value(v) => locate_in_value(v, tail, best),
        toml_edit::Item::None => best,
    }
}

fn locate_in_value(
    v: &toml_edit::Value,
    rest: &[Seg],
    best: Option<std::ops::Range<usize>>,
) -> Option<std::ops::Range<usize>> {
    let Some((first, tail)) = rest.split_first() else {
        return best;
    };
    match (first, v) {
        (Seg::Index(i), toml_edit::Value::Array(a)) => match a.get(*i) {
            Some(e) => locate_in_value(e, tail, e.span().or(best)),
            None => best,
        },
        (Seg::Key(k), toml_edit::Value::InlineTable(t)) => match t.get_key_value(k) {
            Some((key, e)) => match e.as_value() {
                Some(v) => locate_in_value(v, tail, key.span().or(best)),
                None => key.span().or(best),
            },
            None => best,
        },
        _ => best,
    }
}

/// A [`ScenarioError`] for an error of serde (syntax, unknown keys, types, names), located at
/// its span and, since serde's messages carry a span but not the key, prefixed by the key's path
/// as validation's are (`simulation.backend: "tpu" is not known: expected one of cpu, gpu`).
pub fn serde_error(file: &str, text: &str, e: &toml::de::Error) -> ScenarioError {
    let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
    let message = if e.message().trim().is_empty() {
        "invalid TOML: expected a key, a table header or a value".to_string()
    } else {
        e.message().trim().to_string()
    };
    let key = e.span().and_then(|s| path_at(text, s.start));
    ScenarioError {
        file: file.to_string(),
        line,
        col,
        message: match key {
            Some(key) if !message.starts_with(&key.to_string()) => format!("{key}: {message}"),
            _ => message,
        },
    }
}

/// A [`ScenarioError`] for `path` with `message` (prefixed by the path).
pub fn located(file: &str, text: &str, path: &KeyPath, message: &str) -> ScenarioError {
    let (line, col) = locate(text, path)
        .map(|s| line_col(text, s.start))
        .unwrap_or((0, 0));
    ScenarioError {
        file: file.to_string(),
        line,
        col,
        message: format!("{path}: {message}"),
    }
}

/// A validation failure: the key and what is wrong with it.
pub type Invalid = (KeyPath, String);

pub(crate) fn bad<T>(path: KeyPath, message: impl Into<String>) -> Result<T, Invalid> {
    Err((path, message.into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key at the first occurrence of `needle` in `text`.
    fn key_at(text: &str, needle: &str) -> Option<String> {
        path_at(text, text.find(needle).unwrap()).map(|p| p.to_string())
    }

    #[test]
    fn path_at_names_the_key_of_a_value_an_element_or_a_key() {
        let text = "\
# a scenario
[input]
version = 1

[simulation]
threads = \"ten\"

[[walls]]
name = \"box\"
free = [\"x\", \"z\"]
motion = { points = [{ t = 0.0, v = [1.0, 2.0] }] }

[[walls]]
name = \"lid\"
colour = \"red\"
";
        assert_eq!(
            key_at(text, "\"ten\"").as_deref(),
            Some("simulation.threads")
        );
        assert_eq!(key_at(text, "\"z\"").as_deref(), Some("walls[0].free[1]"));
        assert_eq!(
            key_at(text, "2.0").as_deref(),
            Some("walls[0].motion.points[0].v[1]")
        );
        // An unknown key's span is the key itself.
        assert_eq!(key_at(text, "colour").as_deref(), Some("walls[1].colour"));
        assert_eq!(key_at(text, "\"lid\"").as_deref(), Some("walls[1].name"));
        // Outside every key and value (a comment) there is none.
        assert_eq!(key_at(text, "# a scenario"), None);
        assert_eq!(path_at("not = [toml", 0), None);
    }

    #[test]
    fn serde_errors_name_their_key_once() {
        let text = "[input]\nversion = 1\n\n[simulation]\nthreads = \"ten\"\n";
        let e = toml::from_str::<Scenario>(text).unwrap_err();
        let located = serde_error("s.toml", text, &e);
        assert_eq!((located.line, located.col), (5, 11));
        assert!(
            located
                .message
                .starts_with("simulation.threads: invalid type: string \"ten\""),
            "{}",
            located.message
        );
    }
}
