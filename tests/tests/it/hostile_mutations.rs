//! Hostile input (issue #14): mutations of every shipped model and study file, replayed through
//! the loaders, must give an error or a model, never a panic. (Supports every use of the model
//! files, the reproduction of Luo et al. 2021 included: a damaged file must fail with a message,
//! not bring the program down.) No numeric tolerance: the checks are on outcomes and messages.
//!
//! The mutations are those a fuzzer starts with (byte flips, deletions, insertions, truncations,
//! duplicated lines) plus numbers swapped for extreme values (1e308, -0, 1e-320, huge integers).
//! They come from a fixed-seed xorshift generator, so every run replays the same inputs: a failure
//! names the file and the mutant number, which reproduce it. `fuzz/` holds the open-ended
//! (nightly, cargo-fuzz) version of the same search.
//!
//! The loaders read the files a model or study names (`extends`, `Include(file: …)`, a study's
//! `model`) relative to it. A mutant is loaded as if it lay where its original lies, and one that
//! names a file outside the repository's `models/` folder is not loaded, so the test never reads
//! outside the repository.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Component, Path, PathBuf};

use fem_model::Model;
use fem_model::compose::GeneratorSpec;
use fem_model::model::parse_ron;
use follicle_model::{Follicle, Study};

/// A model file with the follicle's sections.
type ModelSpec = fem_model::spec::ModelSpec<follicle_model::sections::FollicleSections>;
/// A study file with the follicle's items.
type StudySpec = fem_model::study::StudySpec<
    follicle_model::study_spec::OutputSpec,
    follicle_model::study_spec::RuleSpec,
    follicle_model::study_spec::FigureSpec,
>;
use integration_tests::model_path;

/// Mutants per shipped file. About 2 s for the whole test in a debug build: most mutants fail
/// to parse at once, and loading a valid one takes a few milliseconds.
const MUTANTS_PER_FILE: u64 = 120;

/// The fixed seed: change it to explore other mutants (and keep it fixed in the repository).
const SEED: u64 = 0x1405_2026_f011_1c1e;

/// xorshift64* (Vigna 2016): tiny, deterministic, and good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }

    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform enough in `0..n` (`n` > 0) for picking positions.
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// Values a number literal is swapped for: the extremes of f64 and of the integer types serde
/// reads counts into, and texts that are not numbers at all.
const EXTREMES: &[&str] = &[
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "0",
    "1e-320",
    "5e-324",
    "-5e-324",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "340282366920938463463374607431768211456",
    "NaN",
    "inf",
    "-inf",
    "\"1e308 * 1e308\"",
    "\"0 / 0\"",
];

/// Fragments an insertion may add: RON punctuation, field names the files use, and hostile
/// expressions.
const FRAGMENTS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "\"",
    "//",
    "/*",
    "r#\"",
    "Some(",
    "extends: \"luo2021.ron\",",
    "remove: [\"k1\"],",
    "value: \"-2^2\",",
    "value: \"((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((1))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))\",",
    "Param(name: \"p\", value: \"p\", unit: \"-\", source: \"\"),",
    "Param(name: \"k1\", value: \"k1 + 1\", unit: \"-\", source: \"\"),",
    "\u{0}",
    "\u{feff}",
    "é",
];

/// One mutation of `text`, chosen by `rng`.
fn mutate(text: &mut Vec<u8>, rng: &mut Rng) {
    if text.is_empty() {
        text.extend_from_slice(rng.pick(FRAGMENTS).as_bytes());
        return;
    }
    let at = rng.below(text.len());
    match rng.below(8) {
        // A flipped bit.
        0 => text[at] ^= 1 << rng.below(8),
        // A deleted run of 1–16 bytes.
        1 => {
            let end = (at + 1 + rng.below(16)).min(text.len());
            text.drain(at..end);
        }
        // An inserted fragment or random byte.
        2 => {
            let insert: Vec<u8> =
                if rng.below(4) == 0 { vec![rng.next() as u8] } else { rng.pick(FRAGMENTS).as_bytes().to_vec() };
            text.splice(at..at, insert);
        }
        // Truncated.
        3 => text.truncate(at),
        // A duplicated line, or a deleted one.
        4 | 5 => {
            let (start, end) = line_around(text, at);
            if rng.below(2) == 0 {
                let line = text[start..end].to_vec();
                text.splice(start..start, line);
            } else {
                text.drain(start..end);
            }
        }
        // A number swapped for an extreme value (twice as likely: the loaders' checks are on
        // values).
        _ => {
            let numbers = number_spans(text);
            if !numbers.is_empty() {
                let (start, end) = *rng.pick(&numbers);
                text.splice(start..end, rng.pick(EXTREMES).bytes());
            }
        }
    }
}

/// The line (with its newline) that contains byte `at`.
fn line_around(text: &[u8], at: usize) -> (usize, usize) {
    let start = text[..at].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let end = text[at..].iter().position(|&b| b == b'\n').map_or(text.len(), |i| at + i + 1);
    (start, end)
}

/// Byte ranges of the number literals of `text` (digits, with a sign, a fraction and an
/// exponent), whether in a number field or in an expression string.
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts =
            text[i].is_ascii_digit() && (i == 0 || !(text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_'));
        if !starts {
            i += 1;
            continue;
        }
        let start = if i > 0 && text[i - 1] == b'-' { i - 1 } else { i };
        while i < text.len() && (text[i].is_ascii_digit() || text[i] == b'.') {
            i += 1;
        }
        if i < text.len() && (text[i] == b'e' || text[i] == b'E') {
            i += 1;
            if i < text.len() && (text[i] == b'-' || text[i] == b'+') {
                i += 1;
            }
            while i < text.len() && text[i].is_ascii_digit() {
                i += 1;
            }
        }
        out.push((start, i));
    }
    out
}

/// The repository's `models/` folder, where every file the test reads must lie.
fn models_dir() -> PathBuf {
    model_path("").canonicalize().expect("the models folder")
}

/// Whether `file`, relative to the folder of `from`, names a path inside `root`, judged on the
/// text (`..` pops a component; an absolute path never passes). The shipped tree has no
/// symbolic links, so the text decides.
fn stays_inside(from: &Path, file: &str, root: &Path) -> bool {
    let mut path: Vec<Component> = from.parent().unwrap_or(Path::new("")).components().collect();
    for c in Path::new(file).components() {
        match c {
            Component::Normal(_) => path.push(c),
            Component::CurDir => {}
            Component::ParentDir => {
                if !matches!(path.pop(), Some(Component::Normal(_))) {
                    return false;
                }
            }
            Component::RootDir | Component::Prefix(_) => return false,
        }
    }
    path.iter().collect::<PathBuf>().starts_with(root)
}

/// What happened to the mutants.
#[derive(Debug, Default)]
struct Tally {
    /// Loaded.
    loaded: usize,
    /// Refused with an error.
    refused: usize,
    /// Not loaded: they name a file outside `models/`.
    not_read: usize,
}

/// Loads a mutated model as if it lay at `path`; `Err` with a description on a panic.
fn load_model(text: &str, path: &Path, root: &Path, tally: &mut Tally) {
    let label = path.to_str().expect("a UTF-8 path");
    // The loader starts with the same parse, so a text that fails it reads no file.
    if let Ok(spec) = parse_ron::<ModelSpec>(text, label, "Model") {
        let inside = spec.extends.iter().all(|f| stays_inside(path, f, root))
            && spec.generators.iter().all(|g| match g {
                GeneratorSpec::Include { file, .. } => stays_inside(path, file, root),
                _ => true,
            });
        if !inside {
            tally.not_read += 1;
            return;
        }
    }
    match Model::from_ron_with::<Follicle>(text, label) {
        Ok(model) => {
            tally.loaded += 1;
            // Evaluation is part of every use; its errors are fine too.
            let _ = model.evaluate(&[]);
        }
        Err(e) => {
            tally.refused += 1;
            assert!(!e.to_string().is_empty());
        }
    }
}

/// Loads a mutated study as if it lay at `path`.
fn load_study(text: &str, path: &Path, root: &Path, tally: &mut Tally) {
    if let Ok(spec) = parse_ron::<StudySpec>(text, &path.display().to_string(), "Study")
        && !stays_inside(path, &spec.model, root)
    {
        tally.not_read += 1;
        return;
    }
    match Study::from_ron(text, path) {
        Ok(_) => tally.loaded += 1,
        Err(e) => {
            tally.refused += 1;
            assert!(!e.to_string().is_empty());
        }
    }
}

/// The shipped files of `sub` (a folder under `models/`), sorted so that the order is fixed.
fn shipped(sub: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(models_dir().join(sub))
        .expect("list the models")
        .map(|e| e.expect("list the models").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
}

/// A seed per file from its name, so that adding a file leaves the other files' mutants alone.
fn file_seed(path: &Path) -> u64 {
    let name = path.file_name().expect("a file").to_string_lossy();
    // FNV-1a.
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)) ^ SEED
}

type Loader = fn(&str, &Path, &Path, &mut Tally);

/// Replays `mutants(file)` mutants of every file in `files`, collecting panics instead of
/// stopping at the first, and fails naming each panicking file and mutant.
fn replay(files: &[PathBuf], mutants: &dyn Fn(&Path) -> u64, load: Loader) -> Tally {
    let root = models_dir();
    let mut tally = Tally::default();
    let mut panics = Vec::new();
    for path in files {
        let original = std::fs::read(path).expect("read a shipped file");
        let mut rng = Rng::new(file_seed(path));
        for mutant in 0..mutants(path) {
            let mut bytes = original.clone();
            for _ in 0..=rng.below(3) {
                mutate(&mut bytes, &mut rng);
            }
            let text = String::from_utf8_lossy(&bytes);
            let outcome = catch_unwind(AssertUnwindSafe(|| load(&text, path, &root, &mut tally)));
            if let Err(panic) = outcome {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                panics.push(format!("{} mutant {mutant}: {message}\n--- input ---\n{text}\n---", path.display()));
            }
        }
    }
    assert!(panics.is_empty(), "{} mutants panicked:\n{}", panics.len(), panics.join("\n"));
    tally
}

#[test]
fn mutated_model_files_load_or_fail_cleanly() {
    let mut files = shipped("");
    files.extend(shipped("examples"));
    assert!(files.len() >= 5, "the shipped models: {files:?}");
    let tally = replay(&files, &|_| MUTANTS_PER_FILE, load_model);
    check_tally(&tally, files.len() * MUTANTS_PER_FILE as usize);
}

/// Most mutants must reach the loader and some must load, or the test tests nothing.
fn check_tally(tally: &Tally, total: usize) {
    eprintln!("{total} mutants: {tally:?}");
    assert_eq!(tally.loaded + tally.refused + tally.not_read, total, "{tally:?}");
    assert!(tally.loaded > total / 20 && tally.refused > total / 4, "{tally:?}");
    assert!(tally.not_read < total / 20, "{tally:?}");
}

/// Grid points a study's mutants may load in all: a load builds every point, which for the
/// 10⁶-point `fig6-fine.ron` takes about 0.3 s in a debug build.
const STUDY_POINT_BUDGET: usize = 2_000_000;

#[test]
fn mutated_study_files_load_or_fail_cleanly() {
    let files = shipped("studies");
    assert!(files.len() >= 5, "the shipped studies: {files:?}");
    // A study with a large grid gets fewer mutants (at least 2), so that the test stays at a
    // few seconds; the mutants of its smaller siblings cover the same fields.
    let mutants = |path: &Path| {
        let points = Study::from_file(path).expect("a shipped study loads").points.len();
        (STUDY_POINT_BUDGET / points).clamp(2, MUTANTS_PER_FILE as usize) as u64
    };
    let total: u64 = files.iter().map(|f| mutants(f)).sum();
    let tally = replay(&files, &mutants, load_study);
    check_tally(&tally, total as usize);
}

#[test]
fn the_mutator_is_deterministic_and_swaps_numbers() {
    let text = b"Param(name: \"k3\", value: 1e5, unit: \"N/m\"),\nx: \"2 * x_rs - 1.5e-3\"".to_vec();
    assert_eq!(
        number_spans(&text).iter().map(|&(a, b)| &text[a..b]).collect::<Vec<_>>(),
        [&b"1e5"[..], b"2", b"1.5e-3"]
    );
    let run = || {
        let mut rng = Rng::new(SEED);
        let mut t = text.clone();
        (0..50).for_each(|_| mutate(&mut t, &mut rng));
        t
    };
    assert_eq!(run(), run());
    assert_ne!(run(), text);
}

#[test]
fn paths_leaving_the_models_folder_are_not_read() {
    let root = models_dir();
    let study = root.join("studies").join("fig5.ron");
    assert!(stays_inside(&study, "../luo2021.ron", &root));
    assert!(stays_inside(&study, "./../examples/cantilever.ron", &root));
    assert!(!stays_inside(&study, "../../Cargo.toml", &root));
    assert!(!stays_inside(&study, "/etc/passwd", &root));
    let mut tally = Tally::default();
    load_study(
        &std::fs::read_to_string(&study).unwrap().replace("../luo2021.ron", "/etc/passwd"),
        &study,
        &root,
        &mut tally,
    );
    let model = root.join("luo2021-8springs.ron");
    let text = std::fs::read_to_string(&model).unwrap();
    load_model(&text.replace("\"luo2021.ron\"", "\"../../../../../../etc/passwd\""), &model, &root, &mut tally);
    load_model(&text, &model, &root, &mut tally);
    assert_eq!((tally.not_read, tally.loaded), (2, 1), "{tally:?}");
}

// Regression cases: hostile inputs found by hand (issue #14) and by fuzzing (issue #14.5).

/// The baseline model with the value of parameter `k3` replaced by `value` (RON string syntax).
fn baseline_with_k3(value: &str) -> String {
    let text = std::fs::read_to_string(model_path("luo2021.ron")).unwrap();
    let at = text.find("name: \"k3\", value:").expect("k3 in the baseline");
    let start = at + "name: \"k3\", value:".len();
    let end = start + text[start..].find(',').unwrap();
    format!("{}{value}{}", &text[..start], &text[end..])
}

fn load_error(text: &str) -> String {
    let path = model_path("luo2021.ron");
    match Model::from_ron_with::<Follicle>(text, path.to_str().unwrap()) {
        Ok(_) => panic!("loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn hostile_expressions_in_a_model_are_refused_with_the_limit() {
    // Before the fix, each of these overflowed the stack of the recursive expression parser.
    let nested = format!(" \"{}1e5{}\"", "(".repeat(10_000), ")".repeat(10_000));
    let sum = format!(" \"{}\"", vec!["1"; 100_000].join("+"));
    let signs = format!(" \"{}1e5\"", "-".repeat(100_000));
    for text in [&nested, &sum, &signs] {
        let e = load_error(&baseline_with_k3(text));
        assert!(e.contains("parameter \"k3\"") && e.contains("MAX_EXPR_LEN") && e.contains("column 4097"), "{e}");
    }
    let deep = format!(" \"{}1e5{}\"", "(".repeat(100), ")".repeat(100));
    let e = load_error(&baseline_with_k3(&deep));
    assert!(e.contains("MAX_DEPTH") && e.contains("column 65"), "{e}");
    let e = load_error(&baseline_with_k3(&format!(" \"{}\"", vec!["2"; 200].join("^"))));
    assert!(e.contains("MAX_DEPTH"), "{e}");
    // Within the limits, a long flat expression is fine: 1e5 as 1000 terms of 100 (3999
    // characters).
    let path = model_path("luo2021.ron");
    let text = baseline_with_k3(&format!(" \"{}\"", vec!["100"; 1000].join("+")));
    let model = Model::from_ron_with::<Follicle>(&text, path.to_str().unwrap()).unwrap();
    let k3 = model.parameters().index("k3").unwrap();
    assert_eq!(model.evaluate(&[]).unwrap()[k3], 1e5); // integer sums are exact
}

#[test]
fn a_model_with_a_long_parameter_chain_loads() {
    // p0 = 1, p1 = p0 + 1, …: the shape that overflowed the recursive dependency search; 1e4
    // here (the unit test in params.rs takes 1e5) to stay fast in a debug build.
    let n = 10_000;
    let mut text = std::fs::read_to_string(model_path("luo2021.ron")).unwrap();
    let at = text.find("parameters: [").unwrap() + "parameters: [".len();
    let chain: String = (0..n)
        .map(|i| {
            let value = if i == 0 { "1".to_string() } else { format!("\"p{} + 1\"", i - 1) };
            format!("\n        Param(name: \"p{i}\", value: {value}, unit: \"-\", source: \"test\"),")
        })
        .collect();
    text.insert_str(at, &chain);
    let model = Model::from_ron_with::<Follicle>(&text, model_path("luo2021.ron").to_str().unwrap()).unwrap();
    let last = model.parameters().index(&format!("p{}", n - 1)).unwrap();
    assert_eq!(model.evaluate(&[]).unwrap()[last], n as f64);
}

#[test]
fn a_huge_point_count_is_refused() {
    // Found by `mutated_study_files_load_or_fail_cleanly` (fig8.ron mutant 92), reduced.
    let path = model_path("studies/fig8.ron");
    let text = std::fs::read_to_string(&path).unwrap().replace("points: 11)", "points: 9223372036854775807)");
    assert!(text.contains("9223372036854775807"));
    let Err(e) = Study::from_ron(&text, &path) else { panic!("loaded") };
    assert!(e.to_string().contains("limit"), "{e}");
}

#[test]
fn a_huge_beam_chain_count_is_refused() {
    let path = model_path("whole-whisker.ron");
    let text = std::fs::read_to_string(&path).unwrap().replace("count: 20,", "count: 18446744073709551615,");
    assert!(text.contains("18446744073709551615"));
    let Err(e) = Model::from_ron_with::<Follicle>(&text, path.to_str().unwrap()) else { panic!("loaded") };
    assert!(e.to_string().contains("count"), "{e}");
}
