//! `--set KEY=VALUE` overrides and the attribution of errors to them: an error caused by an
//! override names the override (`--set seeds=0`), not only the file.

use super::ExperimentConfig;
use crate::agents::deep::OnPolicyConfig;
use crate::error::{one_line, Error, Result};
use serde::Deserialize;
use std::path::Path;

/// The config of `text` (read from `path`) with `overrides` applied, deserialised but not yet
/// validated.
pub(crate) fn resolve(path: &Path, text: &str, overrides: &[String]) -> Result<ExperimentConfig> {
    let mut table: toml::Table =
        toml::from_str(text).map_err(|err| parse_error(path, text, &err))?;
    if overrides.is_empty() {
        // Deserialising the text itself keeps spans, so schema errors get a line number.
        toml::from_str::<ExperimentConfig>(text).map_err(|err| parse_error(path, text, &err))?;
    }
    let base = table.clone();
    for assignment in overrides {
        apply(path, &mut table, assignment)?;
    }
    from_table(table).map_err(|err| Error::Config {
        file: path.to_path_buf(),
        key: blame(path, base, overrides).unwrap_or_else(|| {
            // the file alone fails (a check serde's spans do not cover): the message names the key
            let with_overrides = !overrides.is_empty();
            if with_overrides {
                "with --set overrides"
            } else {
                ""
            }
            .into()
        }),
        message: one_line(err.message()),
    })
}

/// A value error from validation, attributed to `file` and to the last override whose key is the
/// bad key or one of its parents (later overrides win, so the last one set the value).
///
/// ```
/// use snakegait::error::Error;
/// use snakegait::experiment::config::overrides::attribute;
/// let err = Error::InvalidValue { key: "tabular.alpha".into(), value: "0".into(), reason: "must be in (0, 1]".into() };
/// let set = ["seeds=2".to_string(), "tabular.alpha=0".to_string()];
/// assert_eq!(
///     attribute(err, "x.toml".as_ref(), &set).to_string(),
///     "x.toml: --set tabular.alpha=0: tabular.alpha = 0: must be in (0, 1]"
/// );
/// ```
#[must_use]
pub fn attribute(err: Error, file: &Path, overrides: &[String]) -> Error {
    match err.in_config(file) {
        Error::ConfigValue {
            file,
            origin: None,
            key,
            value,
            reason,
        } => {
            let path = key.replace('[', ".").replace(']', "");
            let origin = overrides
                .iter()
                .rev()
                .find(|assignment| {
                    let set = assignment.split_once('=').map_or("", |(k, _)| k.trim());
                    !set.is_empty()
                        && (path == set
                            || path.starts_with(&format!("{set}."))
                            || key.split(" / ").any(|part| part == set))
                })
                .map(|assignment| format!("--set {assignment}"));
            Error::ConfigValue {
                file,
                origin,
                key,
                value,
                reason,
            }
        }
        other => other,
    }
}

/// A TOML syntax or schema error as one line with the line number, when the source text is known,
/// and the dotted key assigned on that line (serde names the value, not the key).
fn parse_error(path: &Path, text: &str, err: &toml::de::Error) -> Error {
    let at = err
        .span()
        .filter(|_| !text.is_empty())
        .map(|span| span.start.min(text.len()));
    Error::Config {
        file: path.to_path_buf(),
        key: at.map_or_else(String::new, |at| {
            let line = text[..at].matches('\n').count() + 1;
            match key_on_line(text, line) {
                Some(key) => format!("line {line} ({key})"),
                None => format!("line {line}"),
            }
        }),
        message: one_line(err.message()),
    }
}

/// The dotted key that line `line` (1-based) of a TOML text assigns, under the last `[table]` or
/// `[[array]]` header above it; `None` for a line that assigns nothing.
///
/// ```
/// # use snakegait::experiment::config::overrides::key_on_line;
/// let text = "seeds = 2\n[mo_dqn]\n# a comment\nconditioned = \"yes\"\n";
/// assert_eq!(key_on_line(text, 4).as_deref(), Some("mo_dqn.conditioned"));
/// assert_eq!(key_on_line(text, 1).as_deref(), Some("seeds"));
/// assert_eq!(key_on_line(text, 3), None);
/// assert_eq!(key_on_line("[[scenarios]]\nname = 1\n", 2).as_deref(), Some("scenarios.name"));
/// ```
#[must_use]
pub fn key_on_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let (key, _) = lines.get(line.checked_sub(1)?)?.split_once('=')?;
    let key = key.trim();
    if key.is_empty() || key.starts_with('#') || key.starts_with('[') {
        return None;
    }
    let table = lines[..line - 1].iter().rev().find_map(|l| {
        let l = l.trim();
        l.starts_with('[')
            .then(|| l.trim_matches(['[', ']']).trim())
    });
    Some(match table {
        Some(table) => format!("{table}.{key}"),
        None => key.to_string(),
    })
}

/// The config of a parsed (and overridden) table: scenario tables merged, the on-policy sections'
/// per-algorithm defaults filled in.
pub(super) fn from_table(
    mut table: toml::Table,
) -> std::result::Result<ExperimentConfig, toml::de::Error> {
    sections_are_tables(&table, section_template(), "")
        .map_err(<toml::de::Error as serde::de::Error>::custom)?;
    merge_scenario_tables(&mut table);
    for (section, defaults) in [
        ("ppo", OnPolicyConfig::ppo()),
        ("ac", OnPolicyConfig::ac()),
        ("vpg", OnPolicyConfig::vpg()),
    ] {
        fill_section_defaults(&mut table, section, &defaults);
    }
    ExperimentConfig::deserialize(toml::Value::Table(table))
}

/// A config with every section present (the optional ones too), serialised: where it has a
/// table, the schema reads a section.
fn section_template() -> &'static toml::Table {
    const TEMPLATE: &str = r#"
name = "template"
model = "model.xml"
episodes = 1
methods = ["FI-MORL"]
scenarios = [{ name = "t", schedule = [{ episode = 0, w = 0.5 }], tabular = {} }]
physics = { timestep_s = 0.002 }
"#;
    static TABLE: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let config: ExperimentConfig = toml::from_str(TEMPLATE).expect("the template deserialises");
        match toml::Value::try_from(&config) {
            Ok(toml::Value::Table(table)) => table,
            other => panic!("a config serialises to a table, not {other:?}"),
        }
    })
}

/// Every value of `table` where `template` has a section (a table, or an array of tables) is one:
/// serde would otherwise read an array positionally into a section's fields (`tabular = [0.5]`
/// as `alpha`) and an empty one as all defaults (`env = []`).
///
/// ```
/// # use snakegait::experiment::config::ExperimentConfig;
/// let err = ExperimentConfig::load("experiments/smoke.toml".as_ref(), &["tabular=[0.5]".into()]).unwrap_err();
/// assert!(err.to_string().contains("--set tabular=[0.5]: tabular: expected a table"), "{err}");
/// ```
fn sections_are_tables(
    table: &toml::Table,
    template: &toml::Table,
    prefix: &str,
) -> std::result::Result<(), String> {
    for (key, value) in table {
        let path = format!("{prefix}{key}");
        match (template.get(key), value) {
            (Some(toml::Value::Table(section)), toml::Value::Table(given)) => {
                sections_are_tables(given, section, &format!("{path}."))?;
            }
            (Some(toml::Value::Table(_)), other) => {
                return Err(format!(
                    "{path}: expected a table ([{path}] or {key} = {{ ... }}), found {}",
                    other.type_str()
                ));
            }
            (Some(toml::Value::Array(items)), toml::Value::Array(given)) => {
                let Some(toml::Value::Table(element)) = items.first() else {
                    continue;
                };
                for (i, item) in given.iter().enumerate() {
                    match item {
                        toml::Value::Table(item) => {
                            sections_are_tables(item, element, &format!("{path}[{i}]."))?;
                        }
                        other => {
                            return Err(format!(
                                "{path}[{i}]: expected a table, found {}",
                                other.type_str()
                            ))
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The first `--set` assignment after which the config no longer deserialises (a type error in an
/// override has no span to name it otherwise); `None` if the file alone already fails.
fn blame(path: &Path, mut table: toml::Table, overrides: &[String]) -> Option<String> {
    from_table(table.clone()).ok()?;
    overrides
        .iter()
        .find(|assignment| {
            apply(path, &mut table, assignment).is_err() || from_table(table.clone()).is_err()
        })
        .map(|assignment| format!("--set {assignment}"))
}

/// Applies one `KEY=VALUE`: the value is parsed as TOML (a bare word falls back to a string) and
/// written at the dotted path, creating tables as needed. Unknown keys are caught by
/// `deny_unknown_fields` afterwards.
pub(crate) fn apply(path: &Path, table: &mut toml::Table, assignment: &str) -> Result<()> {
    let invalid = |message: String| Error::Config {
        file: path.to_path_buf(),
        key: format!("--set {assignment}"),
        message,
    };
    if assignment.contains(['\n', '\r']) {
        return Err(Error::Config {
            file: path.to_path_buf(),
            key: format!("--set {}", assignment.escape_debug()),
            message: "spans more than one line; give each KEY=VALUE its own --set".into(),
        });
    }
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| invalid("expected KEY=VALUE".into()))?;
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut parsed) => parsed.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.trim().to_string()),
    };
    let mut parts: Vec<&str> = key.trim().split('.').collect();
    let last = parts
        .pop()
        .filter(|k| !k.is_empty())
        .ok_or_else(|| invalid("empty key".into()))?;
    let mut node = table;
    for part in parts {
        let entry = node
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        node = entry
            .as_table_mut()
            .ok_or_else(|| invalid(format!("'{part}' is not a table")))?;
    }
    node.insert(last.to_string(), value);
    Ok(())
}

/// Fills the keys a `[section]` table does not set with that algorithm's defaults (the three
/// on-policy learners share one struct but not its defaults).
fn fill_section_defaults(table: &mut toml::Table, section: &str, defaults: &OnPolicyConfig) {
    let Some(own) = table.get_mut(section).and_then(|v| v.as_table_mut()) else {
        return;
    };
    let defaults = toml::Table::try_from(defaults).expect("plain struct serialises");
    for (key, value) in defaults {
        own.entry(key).or_insert(value);
    }
}

/// Fills each scenario's `tabular` table with the top-level `[tabular]` keys it does not set.
fn merge_scenario_tables(table: &mut toml::Table) {
    let global = table
        .get("tabular")
        .and_then(|v| v.as_table())
        .cloned()
        .unwrap_or_default();
    let Some(scenarios) = table.get_mut("scenarios").and_then(|v| v.as_array_mut()) else {
        return;
    };
    for scenario in scenarios {
        if let Some(own) = scenario.get_mut("tabular").and_then(|v| v.as_table_mut()) {
            for (key, value) in &global {
                own.entry(key.clone()).or_insert_with(|| value.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn an_override_writes_its_value_at_the_dotted_path() {
        let mut t = table("seeds = 3\n[tabular]\nalpha = 0.1\n");
        let path = Path::new("x.toml");
        apply(path, &mut t, "tabular.epsilon=0.2").unwrap();
        apply(path, &mut t, "seeds=5").unwrap();
        apply(path, &mut t, "report.curve_block=7").unwrap();
        apply(path, &mut t, "name=bare words").unwrap();
        assert_eq!(t["tabular"]["epsilon"].as_float(), Some(0.2));
        assert_eq!(t["tabular"]["alpha"].as_float(), Some(0.1));
        assert_eq!(t["seeds"].as_integer(), Some(5));
        assert_eq!(t["report"]["curve_block"].as_integer(), Some(7));
        assert_eq!(t["name"].as_str(), Some("bare words"));
    }

    #[test]
    fn malformed_overrides_name_themselves() {
        let mut t = table("seeds = 3\n");
        let path = Path::new("x.toml");
        for (assignment, needle) in [
            ("seeds", "expected KEY=VALUE"),
            ("=3", "empty key"),
            ("seeds.inner=1", "'seeds' is not a table"),
        ] {
            let message = apply(path, &mut t, assignment).unwrap_err().to_string();
            assert!(
                message.contains(&format!("--set {assignment}")) && message.contains(needle),
                "{message}"
            );
        }
    }

    #[test]
    fn a_value_error_blames_the_last_override_of_its_key_or_a_parent() {
        let err = |key: &str| crate::invalid!(key, "v", "r");
        let set: Vec<String> = ["seeds=0", "scenarios=[]", "tabular.alpha=2", "seeds=1"]
            .map(String::from)
            .to_vec();
        let origin = |key: &str| match attribute(err(key), Path::new("f.toml"), &set) {
            Error::ConfigValue { origin, .. } => origin,
            other => panic!("{other}"),
        };
        assert_eq!(origin("seeds").as_deref(), Some("--set seeds=1"));
        assert_eq!(
            origin("scenarios[0].schedule[1].w").as_deref(),
            Some("--set scenarios=[]")
        );
        assert_eq!(
            origin("tabular.alpha").as_deref(),
            Some("--set tabular.alpha=2")
        );
        assert_eq!(origin("tabular.gamma"), None);
        assert_eq!(origin("seedsx"), None);
    }
}
