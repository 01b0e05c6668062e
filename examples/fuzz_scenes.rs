//! Fuzzes the scene parser and validator for a time budget (`scripts/fuzz.sh SECONDS`): mutated
//! RON texts are parsed, validated, analysed and rendered tiny on the CPU; an input that panics is
//! saved to `tests/fuzz-corpus/crash-<n>.ron`, which the test suite then replays.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

use sdfmarch::testing::fuzz::{exercise, mutate, seed_corpus};
use sdfmarch::testing::random::Rng;

fn main() {
    let mut args = std::env::args().skip(1);
    let seconds: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(60);
    let seed: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(1)
    });
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut texts = Vec::new();
    for dir in ["scenes", "tests/fuzz-corpus"] {
        if let Ok(rd) = std::fs::read_dir(root.join(dir)) {
            for e in rd.flatten() {
                if e.path().extension().is_some_and(|x| x == "ron") {
                    if let Ok(b) = std::fs::read(e.path()) {
                        texts.push(String::from_utf8_lossy(&b).into_owned());
                    }
                }
            }
        }
    }
    let corpus = seed_corpus(&texts);
    // Panics are expected to be caught and reported here, not printed by the default hook.
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = Rng::new(seed);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let (mut runs, mut parsed, mut crashes) = (0u64, 0u64, 0u32);
    while Instant::now() < deadline {
        let mut text = mutate(&corpus[rng.below(corpus.len() as u32) as usize], &mut rng);
        for _ in 0..rng.below(4) {
            text = mutate(&text, &mut rng);
        }
        runs += 1;
        match catch_unwind(AssertUnwindSafe(|| exercise(&text))) {
            Ok(ok) => parsed += u64::from(ok),
            Err(_) => {
                let path = root.join(format!("tests/fuzz-corpus/crash-{seed}-{runs}.ron"));
                let _ = std::fs::write(&path, &text);
                eprintln!("panic: input saved to {}", path.display());
                crashes += 1;
            }
        }
    }
    println!("fuzz: {runs} inputs in {seconds} s (seed {seed}), {parsed} parsed, {crashes} panics");
    if crashes > 0 {
        std::process::exit(1);
    }
}
