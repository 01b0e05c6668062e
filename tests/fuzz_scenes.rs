//! The scene parser and validator never panic: a fixed budget of mutated inputs in the test
//! suite (`scripts/fuzz.sh SECONDS` runs longer), plus every saved input in `tests/fuzz-corpus/`.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use sdfmarch::testing::fuzz::{exercise, mutate, seed_corpus};
use sdfmarch::testing::random::Rng;

mod common;

fn corpus_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus")
}

#[test]
fn saved_fuzz_inputs_do_not_panic() {
    let mut n = 0;
    for entry in std::fs::read_dir(corpus_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            let text = String::from_utf8_lossy(&std::fs::read(&path).unwrap()).into_owned();
            let r = catch_unwind(AssertUnwindSafe(|| exercise(&text)));
            assert!(r.is_ok(), "{} panics", path.display());
            n += 1;
        }
    }
    assert!(n > 0, "the regression corpus is empty");
}

#[test]
fn mutated_scenes_never_panic() {
    let examples: Vec<String> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes"))
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .map(|p| std::fs::read_to_string(p).unwrap())
            .collect();
    let corpus = seed_corpus(&examples);
    let mut rng = Rng::new(2026);
    let (mut parsed, mut total) = (0, 0);
    for i in 0..3000 {
        let base = &corpus[i % corpus.len()];
        let mut text = mutate(base, &mut rng);
        for _ in 0..rng.below(3) {
            text = mutate(&text, &mut rng);
        }
        let r = catch_unwind(AssertUnwindSafe(|| exercise(&text)));
        match r {
            Ok(ok) => {
                parsed += usize::from(ok);
                total += 1;
            }
            Err(_) => {
                let path = common::output_dir().join(format!("fuzz-crash-{i}.ron"));
                std::fs::write(&path, &text).unwrap();
                panic!(
                    "input {i} panics; saved to {} (add it to tests/fuzz-corpus/)",
                    path.display()
                );
            }
        }
    }
    // The mutations must reach past the parser: some inputs parse and render.
    assert!(
        parsed > 100,
        "only {parsed} of {total} mutated inputs parsed"
    );
}
