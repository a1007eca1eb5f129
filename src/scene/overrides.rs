//! `--set KEY=VALUE`: a dotted path into the scene file, checked against the scene's fields.

use super::{material_set, Scene};
use crate::error::SimError;

/// Applies every `key=value` in order, then validates the result once (so a combination
/// may pass through values that are only valid together).
pub fn apply_sets(scene: &Scene, assignments: &[String]) -> Result<Scene, SimError> {
    let mut s = scene.clone();
    for a in assignments {
        s = set_unchecked(&s, a)?;
    }
    s.validate()?;
    Ok(s)
}

/// Applies `key=value` to the scene and validates it. The value is read as TOML (a number,
/// `true`/`false`, or a bare word taken as a string). `material_set=NAME` also reloads the
/// material tables.
pub fn apply_set(scene: &Scene, assignment: &str) -> Result<Scene, SimError> {
    let s = set_unchecked(scene, assignment)?;
    s.validate()?;
    Ok(s)
}

fn set_unchecked(scene: &Scene, assignment: &str) -> Result<Scene, SimError> {
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| SimError::invalid("--set", format!("`{assignment}` is not KEY=VALUE")))?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(SimError::invalid(
            "--set",
            format!("`{assignment}`: KEY must be a dotted scene path such as roller.speed_mm_s"),
        ));
    }
    let mut doc: toml::Value = toml::Value::try_from(scene).map_err(|e| SimError::invalid("--set", e.to_string()))?;
    let parts: Vec<&str> = key.split('.').collect();
    let mut node = &mut doc;
    for (k, part) in parts.iter().enumerate() {
        let table = node
            .as_table_mut()
            .ok_or_else(|| SimError::invalid(key, format!("`{}` is not a table", parts[..k].join("."))))?;
        if !table.contains_key(*part) {
            let known: Vec<&str> = table.keys().map(|s| s.as_str()).collect();
            return Err(SimError::invalid(
                key,
                format!("no field `{part}` here; the fields are: {}", known.join(", ")),
            ));
        }
        node = table
            .get_mut(*part)
            .ok_or_else(|| SimError::invalid(key, "no such field"))?;
    }
    let value = parse_value(raw);
    let fits = matches!(
        (&*node, &value),
        (toml::Value::Float(_), toml::Value::Float(_) | toml::Value::Integer(_))
            | (toml::Value::Integer(_), toml::Value::Integer(_))
            | (toml::Value::Boolean(_), toml::Value::Boolean(_))
            | (toml::Value::String(_), _)
    );
    if !fits {
        return Err(SimError::invalid(
            key,
            format!("`{raw}` is not {} like the field's", type_name(node)),
        ));
    }
    *node = match (&*node, value) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (toml::Value::String(_), v) => toml::Value::String(match v {
            toml::Value::String(s) => s,
            other => other.to_string(),
        }),
        (_, v) => v,
    };
    let mut out: Scene = doc
        .try_into()
        .map_err(|e: toml::de::Error| SimError::invalid(key, e.message().to_string()))?;
    if key == "material_set" {
        out.materials = material_set(&out.material_set)?;
    }
    Ok(out)
}

fn parse_value(raw: &str) -> toml::Value {
    if let Ok(i) = raw.parse::<i64>() {
        return toml::Value::Integer(i);
    }
    if let Ok(f) = raw.parse::<f64>() {
        return toml::Value::Float(f);
    }
    match raw {
        "true" => toml::Value::Boolean(true),
        "false" => toml::Value::Boolean(false),
        _ => toml::Value::String(raw.trim_matches('"').to_string()),
    }
}

fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::Float(_) => "a number",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::String(_) => "a string",
        _ => "a table",
    }
}
