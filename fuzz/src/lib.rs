//! Shared by the fuzz targets: a sandbox of model files, and the check that keeps a fuzzed file
//! from reading anything outside it.
//!
//! Model files name other files (`extends`, `Include(file: …)`, a study's `model`), relative to
//! the file itself. The loaders read whatever those paths name, so a fuzzed input could make them
//! read any file on the machine (`extends: "/etc/passwd"`). The targets therefore load fuzzed
//! text as if it lay in a temporary copy of `models/`, and skip an input whose paths would leave
//! that copy.

use std::path::{Component, Path, PathBuf};
use std::sync::OnceLock;

use fem_model::compose::GeneratorSpec;
/// A model file with the follicle's sections.
pub type ModelSpec = fem_model::spec::ModelSpec<follicle_model::sections::FollicleSections>;
use fem_model::study::MAX_POINTS;
use fem_model::study::spec::{AxisSpec, ValuesSpec};

/// A study file with the follicle's items.
pub type StudySpec = fem_model::study::StudySpec<
    follicle_model::study_spec::OutputSpec,
    follicle_model::study_spec::RuleSpec,
    follicle_model::study_spec::FigureSpec,
>;

/// A temporary copy of the shipped `models/` tree (top level, `examples/`, `studies/`), made
/// once per process: `root/models/…`.
pub struct Sandbox {
    /// The folder everything read must stay in.
    pub root: PathBuf,
    /// `root/models`, where a fuzzed model file is taken to lie.
    pub models: PathBuf,
}

/// The sandbox of this process, created on first use. One folder per process id, so that
/// parallel fuzzing jobs do not share files; it is small (the shipped models, < 100 kB) and left
/// in the temporary folder when libFuzzer exits (it exits without running destructors).
pub fn sandbox() -> &'static Sandbox {
    static SANDBOX: OnceLock<Sandbox> = OnceLock::new();
    SANDBOX.get_or_init(|| {
        let shipped = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../models"));
        let root = std::env::temp_dir().join(format!("follicle-fuzz-{}", std::process::id()));
        let models = root.join("models");
        for sub in ["", "examples", "studies"] {
            let (from, to) = (shipped.join(sub), models.join(sub));
            std::fs::create_dir_all(&to).expect("create the sandbox");
            for entry in std::fs::read_dir(&from).expect("list the shipped models") {
                let path = entry.expect("list the shipped models").path();
                if path.extension().is_some_and(|e| e == "ron") {
                    std::fs::copy(&path, to.join(path.file_name().expect("a file"))).expect("copy a model");
                }
            }
        }
        Sandbox { root, models }
    })
}

/// Whether `file`, taken relative to the folder of `from`, names a path inside `root`, judged
/// on the text alone (`..` pops a component; an absolute path or a drive prefix never passes).
/// The sandbox holds no symbolic links, so the text decides.
pub fn stays_inside(from: &Path, file: &str, root: &Path) -> bool {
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

/// Whether every file a model specification read from `from` names stays inside `root`.
pub fn model_files_stay_inside(spec: &ModelSpec, from: &Path, root: &Path) -> bool {
    spec.extends.iter().all(|f| stays_inside(from, f, root))
        && spec.generators.iter().all(|g| match g {
            GeneratorSpec::Include { file, .. } => stays_inside(from, file, root),
            _ => true,
        })
}

/// Longest generated beam chain a fuzzed model may ask for. `BeamChain` has no upper bound on
/// `count` (reported with issue #14.5: `count: 18446744073709551615` allocates until the process
/// dies), so without this cap every run ends on that one known finding.
pub const MAX_FUZZ_CHAIN: usize = 10_000;

/// Whether the specification stays within [`MAX_FUZZ_CHAIN`].
pub fn chains_are_small(spec: &ModelSpec) -> bool {
    spec.generators.iter().all(|g| match g {
        GeneratorSpec::BeamChain { count, .. } | GeneratorSpec::CurvedChain { count, .. } => *count <= MAX_FUZZ_CHAIN,
        _ => true,
    })
}

/// Whether every axis of the study asks for at most `MAX_POINTS` points. `values` in
/// `study/mod.rs` builds an axis before it checks that limit (reported with issue #14.5:
/// `points: 9223372036854775807` panics with "capacity overflow", `points: 4294967296` allocates
/// 32 GiB), so without this check every run could end on that one known finding.
pub fn axes_are_small(spec: &StudySpec) -> bool {
    let small = |v: &ValuesSpec| match v {
        ValuesSpec::Linear { points, .. } | ValuesSpec::Log { points, .. } => *points <= MAX_POINTS,
        ValuesSpec::List(_) | ValuesSpec::Uniform { .. } | ValuesSpec::LogUniform { .. } => true,
    };
    spec.vary.iter().all(|a| match a {
        AxisSpec::Param { values, .. } => small(values),
        AxisSpec::SumRatio { sum, ratio, .. } => small(sum) && small(ratio),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_leaving_the_root_are_refused() {
        let root = Path::new("/tmp/sb");
        let from = Path::new("/tmp/sb/models/studies/fuzz.ron");
        assert!(stays_inside(from, "../luo2021.ron", root));
        assert!(stays_inside(from, "./../examples/./cantilever.ron", root));
        assert!(!stays_inside(from, "../../../etc/passwd", root));
        assert!(stays_inside(from, "../../../sb/models/luo2021.ron", root)); // ends inside
        assert!(!stays_inside(from, "/tmp/sb/models/luo2021.ron", root));
        assert!(!stays_inside(from, "/etc/passwd", root));
    }
}
