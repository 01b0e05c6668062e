//! A structure-aware mutation fuzzer for the scene parser and validator: RON texts from a corpus
//! are mutated (numbers replaced by awkward values, node names swapped, ranges deleted, duplicated
//! or truncated, brackets and bytes inserted) and fed to [`Scene::from_ron_str`]; inputs that
//! parse are analysed, lowered and rendered at a tiny size on the CPU. Any panic is a bug.
//!
//! `tests/fuzz_scenes.rs` runs a fixed number of iterations in the test suite;
//! `scripts/fuzz.sh SECONDS` runs it for a time budget and saves crashing inputs to
//! `tests/fuzz-corpus/`, whose files the test suite replays as regression tests.

use super::random::Rng;
use crate::scene::Scene;

/// Awkward values a number may be replaced with.
const AWKWARD: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "0.0",
    "-0.0",
    "-1.0",
    "1e308",
    "-1e308",
    "1e-320",
    "4294967296",
    "99999999999999999999",
    "-7",
    "0",
    "1e39",
    "3.4e38",
    "2",
    "1e-45",
    "0.5",
];

/// Node and field names a name may be replaced with.
const NAMES: &[&str] = &[
    "Sphere",
    "Box",
    "Plane",
    "Torus",
    "Cylinder",
    "Capsule",
    "Union",
    "Intersection",
    "Subtract",
    "SmoothUnion",
    "SmoothIntersection",
    "SmoothSubtract",
    "Translate",
    "Rotate",
    "Scale",
    "Twist",
    "Bend",
    "Repeat",
    "Mirror",
    "Round",
    "Onion",
    "Displace",
    "Material",
    "radius",
    "child",
    "children",
    "count",
    "period",
    "rate",
    "k",
    "half",
    "X",
    "Y",
    "Z",
    "Some",
    "None",
    "Point",
    "Directional",
    "Gradient",
    "Color",
    "settings",
    "camera",
];

/// One mutation of a text.
pub fn mutate(text: &str, rng: &mut Rng) -> String {
    let bytes = text.as_bytes();
    if bytes.is_empty() {
        return "(".into();
    }
    let n = bytes.len();
    let a = rng.below(n as u32) as usize;
    let b = (a + 1 + rng.below(40) as usize).min(n);
    let mut out: Vec<u8> = match rng.below(8) {
        // Replace a number with an awkward value.
        0 | 1 => {
            let starts: Vec<usize> = (0..n)
                .filter(|&i| {
                    (bytes[i].is_ascii_digit() || bytes[i] == b'-')
                        && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric() && bytes[i - 1] != b'.')
                })
                .collect();
            if starts.is_empty() {
                bytes.to_vec()
            } else {
                let s = starts[rng.below(starts.len() as u32) as usize];
                let mut e = s + 1;
                while e < n
                    && (bytes[e].is_ascii_alphanumeric() || matches!(bytes[e], b'.' | b'-' | b'+'))
                {
                    e += 1;
                }
                let v = AWKWARD[rng.below(AWKWARD.len() as u32) as usize];
                [&bytes[..s], v.as_bytes(), &bytes[e..]].concat()
            }
        }
        // Replace an identifier with another name.
        2 => {
            let starts: Vec<usize> = (0..n)
                .filter(|&i| {
                    bytes[i].is_ascii_alphabetic()
                        && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric() && bytes[i - 1] != b'_')
                })
                .collect();
            if starts.is_empty() {
                bytes.to_vec()
            } else {
                let s = starts[rng.below(starts.len() as u32) as usize];
                let mut e = s;
                while e < n && (bytes[e].is_ascii_alphanumeric() || bytes[e] == b'_') {
                    e += 1;
                }
                let v = NAMES[rng.below(NAMES.len() as u32) as usize];
                [&bytes[..s], v.as_bytes(), &bytes[e..]].concat()
            }
        }
        // Delete a range.
        3 => [&bytes[..a], &bytes[b..]].concat(),
        // Duplicate a range.
        4 => [&bytes[..b], &bytes[a..b], &bytes[b..]].concat(),
        // Truncate.
        5 => bytes[..a].to_vec(),
        // Insert syntax.
        6 => {
            let ins: &[&[u8]] = &[
                b"(", b")", b"[", b"]", b",", b":", b"\"", b"//", b"/*", b"Some(", b"\xff", b"\0",
            ];
            let v = ins[rng.below(ins.len() as u32) as usize];
            [&bytes[..a], v, &bytes[a..]].concat()
        }
        // Flip a byte.
        _ => {
            let mut v = bytes.to_vec();
            v[a] ^= 1 << rng.below(8);
            v
        }
    };
    if out.len() > 1 << 20 {
        out.truncate(1 << 20);
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Feeds one input through parsing, validation, analysis, lowering and a tiny CPU render.
/// Returns whether it parsed. Panics (the bug the fuzzer looks for) propagate to the caller.
pub fn exercise(text: &str) -> bool {
    let Ok(mut scene) = Scene::from_ron_str(text, "fuzz.ron") else {
        return false;
    };
    let _ = scene.analyse();
    let _ = scene.to_ron();
    let _ = scene.content_hash();
    // Keep the render cheap whatever the input asked for.
    scene.settings.max_steps = scene.settings.max_steps.min(64);
    if let Some(sh) = &mut scene.settings.shadows {
        sh.max_steps = sh.max_steps.min(16);
    }
    let frame = crate::cpu::render(&scene, 3, 2, crate::precision::Precision::F32, &|_| {});
    let _ = frame.non_finite_count();
    let frame = crate::cpu::render(&scene, 2, 1, crate::precision::Precision::F64, &|_| {});
    let _ = frame.non_finite_count();
    true
}

/// The starting corpus: the shipped example scenes' texts and some random scenes.
pub fn seed_corpus(extra: &[String]) -> Vec<String> {
    let mut corpus = vec![Scene::SEED_RON.to_string()];
    corpus.extend(extra.iter().cloned());
    for seed in 0..8 {
        corpus.push(super::random::random_scene(seed, 3).to_ron());
    }
    corpus
}
