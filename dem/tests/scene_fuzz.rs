//! Scene files mutated at random (values, types, missing and extra keys, duplicated lines,
//! truncation) either build or give a clean error: never a panic, and no mutation makes the
//! set-up allocate without bound (counts and sizes have limits that the errors name).

use granvdf_dem::presets;
use granvdf_dem::scene::Scene;
use granvdf_dem::System;
use proptest::prelude::*;

/// Valid scenes to mutate: the letter's bed, free cooling, the undulation (small N), and an
/// explicit two-sphere scene.
fn bases() -> Vec<String> {
    let mut v: Vec<String> = [
        "paper/steady-1000-6.5",
        "lowfriction/cooling-10000-7.2",
        "paper/undulation-1300",
        "paper/no-tangential-1000-6.5",
    ]
    .iter()
    .map(|n| {
        let mut s = presets::preset(n).unwrap_or_else(|| panic!("preset {n}"));
        s.particles.as_mut().unwrap().count = 30;
        s.to_toml()
    })
    .collect();
    v.push("[box]\nlx = 10.0\nly = 10.0\nheight = 1.8\n[drive]\namplitude = 0.0\n[run]\ntime = 0.1\nmeasure_from_time = 0.0\n[[sphere]]\nx = [2.0, 5.0, 0.5]\nv = [1.0, 0.0, 0.0]\n[[sphere]]\nx = [4.0, 5.0, 0.5]\n".into());
    v
}

const VALUES: [&str; 22] = [
    "0",
    "-1",
    "1",
    "2",
    "0.5",
    "1e300",
    "-1e-300",
    "1e-9",
    "nan",
    "inf",
    "-inf",
    "123456789",
    "18446744073709551615",
    "\"text\"",
    "true",
    "[1, 2]",
    "[0.0, 1e9]",
    "[]",
    "{}",
    "[1, 2, 3]",
    "\"ab2\"",
    "\"literal\"",
];

#[derive(Debug, Clone)]
enum Mutation {
    Value(usize, usize),
    Delete(usize),
    Extra(usize, usize),
    Duplicate(usize),
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), 0..VALUES.len()).prop_map(|(l, v)| Mutation::Value(l, v)),
        1 => any::<usize>().prop_map(Mutation::Delete),
        1 => (any::<usize>(), 0..3usize).prop_map(|(l, k)| Mutation::Extra(l, k)),
        1 => any::<usize>().prop_map(Mutation::Duplicate),
        1 => any::<usize>().prop_map(Mutation::Truncate),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len().max(1);
    match *m {
        Mutation::Value(l, v) => {
            // the l-th line holding a value
            let with: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].contains(" = "))
                .collect();
            if let Some(&k) = with.get(l % with.len().max(1)) {
                let key = lines[k].split(" = ").next().unwrap().to_string();
                lines[k] = format!("{key} = {}", VALUES[v]);
            }
        }
        Mutation::Delete(l) => {
            if !lines.is_empty() {
                lines.remove(l % n);
            }
        }
        Mutation::Extra(l, k) => lines.insert(
            l % n,
            ["centre_offset = 0.1", "[unknown]", "dt = 1e-4"][k].to_string(),
        ),
        Mutation::Duplicate(l) => {
            if !lines.is_empty() {
                let d = lines[l % n].clone();
                lines.insert(l % n, d);
            }
        }
        Mutation::Truncate(at) => {
            let t = lines.join("\n");
            let cut = at % (t.len() + 1);
            let cut = (0..=cut)
                .rev()
                .find(|&c| t.is_char_boundary(c))
                .unwrap_or(0);
            return t[..cut].to_string();
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]
    #[test]
    fn a_mutated_scene_builds_or_gives_a_clean_error(base in 0..5usize, ms in proptest::collection::vec(mutation(), 1..4)) {
        let mut text = bases()[base].clone();
        for m in &ms {
            text = apply(&text, m);
        }
        if let Ok(p) = std::env::var("GRANVDF_FUZZ_LOG") {
            std::fs::write(p, &text).unwrap();
        }
        let outcome = Scene::from_toml(&text).and_then(|s| s.build()).and_then(|b| System::new(b.config, &b.spheres, &b.fixed).map(|_| ()));
        if let Err(e) = outcome {
            let msg = e.to_string();
            prop_assert!(!msg.trim().is_empty());
        }
    }
}
