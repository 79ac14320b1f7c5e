//! Build script: (1) records the git commit and a hash of the sources for the provenance of
//! every summary.json;
//! (2) reads the FMI contract `modelDescription/modelDescription.xml` and generates the
//! value-reference table and GUID used by `src/fmi` (`$OUT_DIR/fmi_model.rs`). The build fails
//! when the XML breaks a rule the adapter relies on (unique value references per type, start
//! values where the standard needs them, the ModelStructure listing every output, the model
//! identifier and version matching the crate), and the adapter matches exhaustively on the
//! generated variable enum, so a variable added to the XML and not handled in code, or
//! handled in code and not in the XML, does not compile.

use std::collections::BTreeSet;
use std::fmt::Write as _;

fn main() {
    commit();
    source_hash();
    fmi_model();
}

/// FNV-1a over the paths and contents of what the model is built from (src/, the manifest,
/// the lock file, this script, the FMI contract), so that a summary can say whether this
/// build's code made it whatever the commit (a commit of docs alone changes nothing here).
fn source_hash() {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(std::path::Path::new("src"), &mut files);
    for f in [
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
        "modelDescription/modelDescription.xml",
    ] {
        files.push(f.into());
    }
    files.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in &files {
        let bytes = std::fs::read(f).unwrap_or_default();
        for b in f.to_string_lossy().bytes().chain([0u8]).chain(bytes) {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    println!("cargo:rustc-env=HBSFRAC_SOURCE_HASH={h:016x}");
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=Cargo.lock");
    println!("cargo:rerun-if-changed=build.rs");
}

fn commit() {
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .map(|o| !o.stdout.is_empty())
        .unwrap_or(false);
    let tag = if dirty {
        format!("{commit}-dirty")
    } else {
        commit
    };
    println!("cargo:rustc-env=HBSFRAC_GIT_COMMIT={tag}");
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
    // dlclose of the FMU library must never unmap code that a worker thread still runs
    println!("cargo:rustc-cdylib-link-arg=-Wl,-z,nodelete");
}

fn camel(name: &str) -> String {
    name.split('_')
        .map(|w| {
            let mut c = w.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

fn fail(msg: String) -> ! {
    panic!("modelDescription/modelDescription.xml: {msg}");
}

fn fmi_model() {
    let path = "modelDescription/modelDescription.xml";
    println!("cargo:rerun-if-changed={path}");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| fail(e.to_string()));
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| fail(e.to_string()));
    let root = doc.root_element();
    if root.attribute("fmiVersion") != Some("2.0") {
        fail("fmiVersion must be 2.0".into());
    }
    let guid = root
        .attribute("guid")
        .unwrap_or_else(|| fail("no guid".into()));
    let version = root.attribute("version").unwrap_or("");
    let pkg = std::env::var("CARGO_PKG_VERSION").unwrap();
    if version != pkg {
        fail(format!(
            "version=\"{version}\" differs from the crate version {pkg}"
        ));
    }
    let child = |name: &str| {
        root.children()
            .find(|n| n.has_tag_name(name))
            .unwrap_or_else(|| fail(format!("no <{name}>")))
    };
    let cs = child("CoSimulation");
    let ident = cs.attribute("modelIdentifier").unwrap_or("");
    let crate_name = std::env::var("CARGO_PKG_NAME").unwrap();
    if ident != crate_name {
        fail(format!(
            "modelIdentifier \"{ident}\" must be the library name \"{crate_name}\""
        ));
    }
    let caps: Vec<(String, bool)> = cs
        .attributes()
        .filter(|a| a.value() == "true" || a.value() == "false")
        .map(|a| (a.name().to_string(), a.value() == "true"))
        .collect();
    let cats: Vec<String> = child("LogCategories")
        .children()
        .filter(|n| n.has_tag_name("Category"))
        .map(|n| n.attribute("name").unwrap().to_string())
        .collect();
    let mut units = BTreeSet::new();
    for u in child("UnitDefinitions")
        .children()
        .filter(|n| n.has_tag_name("Unit"))
    {
        units.insert(u.attribute("name").unwrap().to_string());
    }
    let mut enum_items: std::collections::BTreeMap<String, Vec<(String, i64)>> = Default::default();
    for t in child("TypeDefinitions")
        .children()
        .filter(|n| n.has_tag_name("SimpleType"))
    {
        let name = t.attribute("name").unwrap().to_string();
        if let Some(e) = t.children().find(|n| n.has_tag_name("Enumeration")) {
            let items = e
                .children()
                .filter(|n| n.has_tag_name("Item"))
                .map(|i| {
                    (
                        i.attribute("name").unwrap().to_string(),
                        i.attribute("value").unwrap().parse::<i64>().unwrap(),
                    )
                })
                .collect();
            enum_items.insert(name, items);
        }
    }

    struct V {
        name: String,
        vr: u32,
        kind: &'static str,
        causality: String,
        variability: String,
        start: Option<String>,
        min: Option<String>,
        max: Option<String>,
        unit: Option<String>,
        declared: Option<String>,
    }
    let mut vars: Vec<V> = Vec::new();
    for sv in child("ModelVariables")
        .children()
        .filter(|n| n.has_tag_name("ScalarVariable"))
    {
        let name = sv.attribute("name").unwrap().to_string();
        let vr: u32 = sv
            .attribute("valueReference")
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| fail(format!("{name}: bad valueReference")));
        let causality = sv.attribute("causality").unwrap_or("local").to_string();
        let variability = sv
            .attribute("variability")
            .unwrap_or("continuous")
            .to_string();
        let el = sv
            .children()
            .find(|n| n.is_element())
            .unwrap_or_else(|| fail(format!("{name}: no type element")));
        let kind = match el.tag_name().name() {
            "Real" => "Real",
            "Integer" => "Integer",
            "Boolean" => "Boolean",
            "String" => "String",
            "Enumeration" => "Enumeration",
            other => fail(format!("{name}: unknown type {other}")),
        };
        let start = el.attribute("start").map(str::to_string);
        if kind != "Real" && variability == "continuous" {
            fail(format!("{name}: only Real variables may be continuous"));
        }
        if (causality == "input" || causality == "parameter") && start.is_none() {
            fail(format!("{name}: inputs and parameters need a start value"));
        }
        if causality == "output" && start.is_some() {
            fail(format!("{name}: a calculated output has no start value"));
        }
        if causality == "parameter" && variability != "fixed" {
            fail(format!(
                "{name}: parameters are fixed (set before initialisation ends)"
            ));
        }
        let unit = el.attribute("unit").map(str::to_string);
        if let Some(u) = &unit {
            if !units.contains(u) {
                fail(format!("{name}: unit {u} is not in UnitDefinitions"));
            }
        }
        let declared = el.attribute("declaredType").map(str::to_string);
        if kind == "Enumeration" && !enum_items.contains_key(declared.as_deref().unwrap_or("")) {
            fail(format!("{name}: unknown declaredType"));
        }
        if !name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        {
            fail(format!("{name}: names are snake_case"));
        }
        vars.push(V {
            name,
            vr,
            kind,
            causality,
            variability,
            start,
            min: el.attribute("min").map(str::to_string),
            max: el.attribute("max").map(str::to_string),
            unit,
            declared,
        });
    }
    // value references are unique per base type (Enumeration shares Integer's)
    let mut seen = BTreeSet::new();
    for v in &vars {
        let base = if v.kind == "Enumeration" {
            "Integer"
        } else {
            v.kind
        };
        if !seen.insert((base, v.vr)) {
            fail(format!("{}: value reference {} used twice", v.name, v.vr));
        }
    }
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == "output")
        .map(|(k, _)| k + 1)
        .collect();
    let ms = child("ModelStructure");
    for section in ["Outputs", "InitialUnknowns"] {
        let listed: Vec<usize> = ms
            .children()
            .find(|n| n.has_tag_name(section))
            .map(|s| {
                s.children()
                    .filter(|n| n.has_tag_name("Unknown"))
                    .map(|u| u.attribute("index").unwrap().parse().unwrap())
                    .collect()
            })
            .unwrap_or_default();
        if listed != outputs {
            fail(format!(
                "ModelStructure/{section} lists {listed:?}; the outputs are at {outputs:?}"
            ));
        }
    }

    let mut out = String::new();
    writeln!(out, "// Generated by build.rs from {path}. Do not edit.").unwrap();
    writeln!(out, "pub const GUID: &str = {guid:?};").unwrap();
    writeln!(out, "pub const MODEL_IDENTIFIER: &str = {ident:?};").unwrap();
    writeln!(out, "pub const LOG_CATEGORIES: &[&str] = &{cats:?};").unwrap();
    writeln!(
        out,
        "/// Boolean capability flags of <CoSimulation>.\npub const CAPABILITIES: &[(&str, bool)] = &{caps:?};"
    )
    .unwrap();
    writeln!(
        out,
        "/// Every variable of the model description.\n#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]\npub enum Var {{"
    )
    .unwrap();
    for v in &vars {
        writeln!(out, "    {},", camel(&v.name)).unwrap();
    }
    writeln!(out, "}}").unwrap();
    writeln!(out, "pub const VARS: &[VarInfo] = &[").unwrap();
    let opt = |o: &Option<String>| match o {
        Some(s) => format!("Some({s:?})"),
        None => "None".into(),
    };
    let optf = |o: &Option<String>| match o {
        Some(s) => format!("Some({:?})", s.parse::<f64>().unwrap()),
        None => "None".into(),
    };
    for v in &vars {
        let items = match &v.declared {
            Some(d) => format!("&{:?}", enum_items[d]),
            None => "&[]".into(),
        };
        writeln!(
            out,
            "    VarInfo {{ var: Var::{}, name: {:?}, vr: {}, kind: Kind::{}, causality: Causality::{}, variability: {:?}, start: {}, min: {}, max: {}, unit: {}, items: {} }},",
            camel(&v.name),
            v.name,
            v.vr,
            v.kind,
            camel(&v.causality),
            v.variability,
            opt(&v.start),
            optf(&v.min),
            optf(&v.max),
            opt(&v.unit),
            items
        )
        .unwrap();
    }
    writeln!(out, "];").unwrap();
    let dest = std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("fmi_model.rs");
    std::fs::write(dest, out).unwrap();
}
