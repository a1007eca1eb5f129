//! Property-based fuzzing of the scene parser and `--set`: mutated preset files and random
//! dotted paths and values are either refused with a message naming a field (what the CLI
//! turns into exit 2) or accepted as a scene whose every number is finite and which passes
//! its own checks; nothing panics.

use proptest::prelude::*;
use spreadscope::scene::overrides::apply_set;
use spreadscope::scene::{presets, Scene};
use spreadscope::SimError;

/// Values a fuzzed field may get: bad numbers, wrong types, extremes, garbage.
const VALUES: [&str; 24] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-308",
    "2",
    "0.5",
    "1000000",
    "18446744073709551616",
    "\"x\"",
    "\"forward\"",
    "\"none\"",
    "true",
    "false",
    "[]",
    "[1, 2]",
    "{}",
    "= =",
    "",
    "\"\"",
];

/// Every number in a TOML tree, with its dotted path.
fn numbers(prefix: &str, v: &toml::Value, out: &mut Vec<(String, f64)>) {
    match v {
        toml::Value::Float(f) => out.push((prefix.to_string(), *f)),
        toml::Value::Integer(i) => out.push((prefix.to_string(), *i as f64)),
        toml::Value::Table(t) => {
            for (k, x) in t {
                numbers(
                    &if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    },
                    x,
                    out,
                );
            }
        }
        toml::Value::Array(a) => a.iter().for_each(|x| numbers(prefix, x, out)),
        _ => {}
    }
}

/// The outcome every input must have: a named refusal, or a scene that is physical.
fn judge(result: Result<Scene, SimError>) -> Result<(), TestCaseError> {
    match result {
        Err(SimError::InvalidParameter { field, message }) => {
            prop_assert!(
                !field.is_empty() && !message.is_empty(),
                "refusal without a field or message"
            );
            Ok(())
        }
        Err(other) => Err(TestCaseError::fail(format!("not a named refusal: {other}"))),
        Ok(scene) => {
            prop_assert!(scene.validate().is_ok(), "an accepted scene fails its own checks");
            prop_assert!(scene.layout().is_ok(), "an accepted scene has no layout");
            let tree: toml::Value = toml::from_str(&scene.to_toml()).expect("a scene serialises");
            let mut nums = Vec::new();
            numbers("", &tree, &mut nums);
            for (path, x) in nums {
                prop_assert!(x.is_finite(), "accepted {path} = {x}");
            }
            Ok(())
        }
    }
}

fn preset_lines() -> Vec<String> {
    presets::quick().to_toml().lines().map(str::to_string).collect()
}

/// The dotted paths of every field of a preset.
fn paths() -> Vec<String> {
    let tree: toml::Value = toml::from_str(&presets::quick().to_toml()).expect("toml");
    fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
        if let toml::Value::Table(t) = v {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                if x.is_table() {
                    walk(&p, x, out);
                } else {
                    out.push(p);
                }
            }
        }
    }
    let mut out = Vec::new();
    walk("", &tree, &mut out);
    out
}

/// Cases per property (each a parse, ~0.1 ms).
const CASES: u32 = 4000;

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    /// A preset file with one to three lines mutated: a value replaced, a line deleted,
    /// duplicated, or a key misspelt.
    #[test]
    fn mutated_scene_files_are_refused_by_name_or_physical(
        edits in prop::collection::vec((0usize..200, 0usize..4, 0usize..VALUES.len()), 1..4)
    ) {
        let mut lines = preset_lines();
        for (at, kind, v) in edits {
            let i = at % lines.len();
            match kind {
                0 => {
                    if let Some((k, _)) = lines[i].split_once('=') {
                        lines[i] = format!("{}= {}", k, VALUES[v]);
                    }
                }
                1 => {
                    lines.remove(i);
                }
                2 => {
                    let l = lines[i].clone();
                    lines.insert(i, l);
                }
                _ => {
                    if let Some((k, rest)) = lines[i].split_once('=') {
                        lines[i] = format!("{}x ={}", k.trim_end(), rest);
                    }
                }
            }
        }
        let text = lines.join("\n");
        // A TOML syntax error is a refusal too, named by line (the parser's own).
        judge(Scene::from_toml_named(&text, "fuzz.toml"))?;
    }

    /// `--set PATH=VALUE` with real paths, real paths with a garbage segment, and garbage.
    #[test]
    fn random_sets_are_refused_by_name_or_physical(
        which in 0usize..1000,
        garbage in "[a-z_.]{0,12}",
        how in 0usize..3,
        v in 0usize..VALUES.len(),
        number in prop::num::f64::ANY,
    ) {
        let known = paths();
        let path = match how {
            0 => known[which % known.len()].clone(),
            1 => format!("{}.{garbage}", known[which % known.len()]),
            _ => garbage.clone(),
        };
        let value = if which % 2 == 0 { VALUES[v].to_string() } else { format!("{number}") };
        judge(apply_set(&presets::quick(), &format!("{path}={value}")))?;
    }
}
