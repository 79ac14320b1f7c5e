//! The parameter reference (`hbsfrac params`, docs/parameters.md): every key of a scene
//! file, with its default under each preset, its allowed values and its meaning, taken from
//! the code. The meanings are the doc comments of the fields in `src/params.rs` (read from
//! its source at build time), the defaults those of [`Params::default`] and
//! [`Knobs::preset`], and the allowed values the message [`Params::validate`] gives for a
//! value out of every range; the value lists of the enumerations are written here, and a
//! test holds them to the enums' variants.

use crate::params::{json_pointer, num, Knobs, Params, Preset};
use serde_json::Value;

/// The source of the parameter structs, whose doc comments are the meanings.
const SOURCE: &str = include_str!("params.rs");

/// One parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Its path in a scene file and `--set` (`fluid.k0`).
    pub path: String,
    /// The Rust type of the field (`f64`, `FarBoundary`, ...).
    pub ty: String,
    /// Its doc comment, on one line.
    pub doc: String,
    /// Its default under each preset, in [`Preset::ALL`]'s order.
    pub defaults: [String; 4],
    /// What [`Params::validate`] allows (empty where no value of its type is refused).
    pub allowed: String,
}

/// A field of a struct in the source: (name, type, doc comment on one line).
type Field = (String, String, String);

/// The fields of every `pub struct` in the source: struct name -> its fields.
fn structs() -> Vec<(String, Vec<Field>)> {
    let mut out = Vec::new();
    let mut current: Option<(String, Vec<Field>)> = None;
    let mut doc: Vec<String> = Vec::new();
    for line in SOURCE.lines() {
        if let Some(name) = line
            .strip_prefix("pub struct ")
            .and_then(|r| r.strip_suffix(" {"))
        {
            current = Some((name.trim().to_string(), Vec::new()));
            doc.clear();
            continue;
        }
        let Some((_, fields)) = current.as_mut() else {
            continue;
        };
        if line == "}" {
            out.push(current.take().unwrap());
            continue;
        }
        let t = line.trim();
        if let Some(d) = t.strip_prefix("///") {
            doc.push(d.trim().to_string());
        } else if t.starts_with("#[") {
            // attributes between the doc and the field
        } else if let Some(f) = t.strip_prefix("pub ") {
            if let Some((name, ty)) = f.split_once(':') {
                let ty = ty.trim().trim_end_matches(',').to_string();
                fields.push((name.trim().to_string(), ty, doc.join(" ")));
            }
            doc.clear();
        } else {
            doc.clear();
        }
    }
    out
}

/// The value at a JSON pointer, as a scene file writes it.
fn show(v: &Value) -> String {
    match v {
        Value::Number(n) if n.is_f64() => num(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => format!("\"{s}\""),
        Value::Array(a) if a.is_empty() => "[]".into(),
        other => other.to_string(),
    }
}

/// What `validate` says of the parameters `base` with `v` at `pointer`: the field it names
/// and what it allows (None when it accepts them, or they do not parse).
fn refusal(base: &Value, pointer: &str, v: Value) -> Option<(String, String)> {
    let mut j = base.clone();
    *j.pointer_mut(pointer)? = v;
    match serde_json::from_value::<Params>(j).ok()?.validate() {
        Err(crate::Error::Param { field, allowed, .. }) => Some((field, allowed)),
        _ => None,
    }
}

/// What `validate` says of a value of `path` out of range: tried with values far outside
/// any range (for an integer, 0 and 2^32 - 1 as well), the first message about this path.
fn allowed(base: &Value, path: &str, ty: &str) -> String {
    let pointer = json_pointer(path);
    let tries: Vec<Value> = match ty {
        "f64" => vec![(1e300).into(), (-1e300).into()],
        "u64" | "u32" | "usize" => vec![u32::MAX.into(), 0.into()],
        _ => Vec::new(),
    };
    for v in tries {
        if let Some((field, allowed)) = refusal(base, &pointer, v) {
            if field == path {
                return allowed;
            }
        }
    }
    match ty {
        "bool" => "true or false".into(),
        "SceneKind" => "\"hf\", \"brazilian\" or \"biaxial\"".into(),
        "Preset" => "\"fast\", \"balanced\", \"accurate\" or \"reference\"".into(),
        "FarBoundary" => "\"drained\" or \"no-flow\"".into(),
        "FluidMethod" => "\"implicit\" or \"explicit\"".into(),
        "SaturationStage" => "\"installation\" or \"consolidated\"".into(),
        "u64" if path == "seed" => "any integer from 0".into(),
        "Vec<(f64, f64)>" => {
            // the range of each element, from a one-point list out of it
            let of = |point: (f64, f64), field: &str| match refusal(
                base,
                &pointer,
                serde_json::json!([[point.0, point.1]]),
            ) {
                Some((f, allowed)) if f == format!("{path}[0].{field}") => {
                    allowed.replace("must be a finite number ", "")
                }
                _ => "?".into(),
            };
            format!(
                "a list of [time, rate] pairs (s, m^3/s): times {}, strictly increasing; rates \
                 {}; empty: the constant `hf.injection_rate`",
                of((1e300, 0.0), "time"),
                of((0.0, 1e300), "rate")
            )
        }
        _ => String::new(),
    }
}

/// Every parameter, in the order of the structs' fields.
pub fn entries() -> Vec<Entry> {
    let all = structs();
    let fields_of = |name: &str| all.iter().find(|(n, _)| n == name).map(|(_, f)| f);
    let presets: Vec<Value> = Preset::ALL
        .iter()
        .map(|&p| {
            let mut params = Params {
                preset: p,
                ..Params::default()
            };
            Knobs::preset(p).set(&mut params);
            serde_json::to_value(&params).expect("parameters serialise")
        })
        .collect();
    let base = serde_json::to_value(Params::default()).expect("parameters serialise");
    let mut out = Vec::new();
    let mut stack: Vec<(String, String)> = vec![(String::new(), "Params".into())];
    // depth first, in field order
    while let Some((prefix, name)) = stack.pop() {
        let Some(fields) = fields_of(&name) else {
            continue;
        };
        let mut nested = Vec::new();
        for (field, ty, doc) in fields {
            let path = if prefix.is_empty() {
                field.clone()
            } else {
                format!("{prefix}.{field}")
            };
            if fields_of(ty).is_some() {
                nested.push((path, ty.clone()));
                continue;
            }
            let pointer = json_pointer(&path);
            let defaults = std::array::from_fn(|k| {
                presets[k]
                    .pointer(&pointer)
                    .map_or_else(|| "?".into(), show)
            });
            out.push(Entry {
                allowed: allowed(&base, &path, ty),
                path,
                ty: ty.clone(),
                doc: doc.clone(),
                defaults,
            });
        }
        stack.extend(nested.into_iter().rev());
    }
    out
}

/// The reference as markdown (docs/parameters.md).
pub fn markdown() -> String {
    let mut s = String::from(
        "# Parameters\n\n\
         Every key of a scene file (`hbsfrac run FILE`, `--params FILE`, TOML or JSON, any \
         subset) and of `--set PATH=VALUE`, with its default, what it allows and what it \
         means. Written by `hbsfrac params > docs/parameters.md` from the code (the fields' doc \
         comments in src/params.rs, the defaults, the presets and the validation's ranges), \
         and checked against it by a test. Units are SI (m, Pa, s, kg; a rate is m^3/s per \
         metre of thickness). Where a preset sets a key (SPEC section 6, docs/accuracy.md) the \
         default column gives it for each: fast / **balanced** (the default) / accurate / \
         reference. `hbsfrac run --print-scene` prints the full resolved set; the FMU's \
         parameters are a subset of these (modelDescription.xml, docs/fmu.md).\n",
    );
    let mut section = String::new();
    for e in entries() {
        let top = e.path.split('.').next().unwrap_or("").to_string();
        let head = if e.path.contains('.') {
            top.clone()
        } else {
            "top level".into()
        };
        if head != section {
            s.push_str(&format!(
                "\n## {}\n\n| key | default | allowed | meaning |\n|---|---|---|---|\n",
                if head == "top level" {
                    head.clone()
                } else {
                    format!("`{head}`")
                }
            ));
            section = head;
        }
        let d = &e.defaults;
        // the preset key names the preset itself in each column
        let default = if d.iter().all(|x| *x == d[1]) || e.path == "preset" {
            format!("`{}`", d[1])
        } else {
            format!("`{}` / **`{}`** / `{}` / `{}`", d[0], d[1], d[2], d[3])
        };
        let allowed = e
            .allowed
            .strip_prefix("must be a finite number in ")
            .or_else(|| e.allowed.strip_prefix("must be "))
            .unwrap_or(&e.allowed);
        s.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            e.path,
            default,
            allowed.replace('|', "\\|"),
            e.doc.replace('|', "\\|")
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every leaf of the parameter set is in the reference, with a meaning and a range or a
    /// set of allowed values.
    #[test]
    fn every_parameter_has_a_meaning_and_allowed_values() {
        let es = entries();
        let mut leaves = Vec::new();
        fn walk(v: &Value, at: String, out: &mut Vec<String>) {
            match v {
                Value::Object(m) => {
                    for (k, x) in m {
                        let p = if at.is_empty() {
                            k.clone()
                        } else {
                            format!("{at}.{k}")
                        };
                        walk(x, p, out);
                    }
                }
                _ => out.push(at),
            }
        }
        walk(
            &serde_json::to_value(Params::default()).unwrap(),
            String::new(),
            &mut leaves,
        );
        let mut paths: Vec<String> = es.iter().map(|e| e.path.clone()).collect();
        paths.sort();
        leaves.sort();
        assert_eq!(paths, leaves);
        for e in &es {
            assert!(
                !e.doc.is_empty(),
                "{}: no doc comment in src/params.rs",
                e.path
            );
            assert!(!e.allowed.is_empty(), "{}: no allowed values", e.path);
        }
    }

    /// The values listed for an enumeration are its variants: each one parses as the type,
    /// and there are as many as the enum in src/params.rs has (a new variant must be listed).
    #[test]
    fn the_listed_values_of_each_enumeration_are_its_variants() {
        use crate::params::{FarBoundary, FluidMethod, SceneKind};
        fn variants(name: &str) -> usize {
            let head = format!("pub enum {name} {{");
            let body = SOURCE
                .split(&head)
                .nth(1)
                .expect("the enum is in params.rs");
            let body = &body[..body.find("\n}").unwrap()];
            body.lines()
                .map(str::trim)
                .filter(|l| {
                    l.strip_suffix(',').is_some_and(|v| {
                        v.chars().next().is_some_and(char::is_uppercase)
                            && v.chars().all(char::is_alphanumeric)
                    })
                })
                .count()
        }
        fn listed(ty: &str) -> Vec<Value> {
            let base = serde_json::to_value(Params::default()).unwrap();
            allowed(&base, "-", ty)
                .split('"')
                .skip(1)
                .step_by(2)
                .map(|v| Value::String(v.into()))
                .collect()
        }
        fn check<T: serde::de::DeserializeOwned>(ty: &str) {
            let vs = listed(ty);
            assert_eq!(vs.len(), variants(ty), "{ty}: {vs:?}");
            for v in vs {
                assert!(serde_json::from_value::<T>(v.clone()).is_ok(), "{ty}: {v}");
            }
        }
        check::<SceneKind>("SceneKind");
        check::<Preset>("Preset");
        check::<FarBoundary>("FarBoundary");
        check::<FluidMethod>("FluidMethod");
        check::<crate::params::SaturationStage>("SaturationStage");
    }

    /// docs/parameters.md is the reference the code writes (`hbsfrac params`).
    #[test]
    fn the_reference_in_docs_is_the_codes() {
        let doc = include_str!("../docs/parameters.md");
        assert!(
            doc == markdown(),
            "docs/parameters.md is out of date: write it again with \
             `cargo run --release -- params > docs/parameters.md`"
        );
    }
}
