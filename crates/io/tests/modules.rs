//! The crate's modules reference each other one way: no module reaches back to one that
//! uses it (atomic writing, the zip container and the JSON header each live in one place,
//! and `export.rs` only chooses the format).

use std::collections::BTreeMap;

#[test]
fn no_module_imports_form_a_loop() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut uses: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        if name == "lib" {
            continue;
        }
        // a module's folder (its submodules, such as its tests) counts as the module
        let text = if p.is_dir() {
            let mut t = String::new();
            for f in std::fs::read_dir(&p).unwrap() {
                t += &std::fs::read_to_string(f.unwrap().path()).unwrap();
            }
            t
        } else {
            std::fs::read_to_string(&p).unwrap()
        };
        let deps: Vec<String> = text
            .match_indices("crate::")
            .map(|(i, _)| {
                text[i + 7..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect::<String>()
            })
            .filter(|d| *d != name)
            .collect();
        let all = uses.entry(name).or_default();
        all.extend(deps);
        all.sort();
        all.dedup();
    }
    assert!(uses.contains_key("export") && uses.contains_key("atomic"));
    // depth-first search for a cycle among the modules
    fn visit(
        m: &str,
        uses: &BTreeMap<String, Vec<String>>,
        path: &mut Vec<String>,
        done: &mut Vec<String>,
    ) {
        if done.iter().any(|d| d == m) {
            return;
        }
        if let Some(i) = path.iter().position(|p| p == m) {
            panic!("import loop: {} -> {m}", path[i..].join(" -> "));
        }
        path.push(m.to_string());
        for d in uses.get(m).into_iter().flatten() {
            if uses.contains_key(d) {
                visit(d, uses, path, done);
            }
        }
        path.pop();
        done.push(m.to_string());
    }
    let mut done = Vec::new();
    for m in uses.keys() {
        visit(m, &uses, &mut Vec::new(), &mut done);
    }
    // and only export.rs names the formats' writers
    for (m, deps) in &uses {
        if m != "export" {
            assert!(!deps.iter().any(|d| d == "export"), "{m} uses export.rs");
        }
    }
}
