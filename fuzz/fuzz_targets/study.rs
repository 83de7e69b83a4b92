//! The study loader: `Study::from_ron(text, path)` on any text, then, for a study that loads,
//! its first grid point run through the study pipeline (solve, outputs, feasibility rules).
//! Errors are fine; a panic, an abort or a hang is a finding.
//!
//! The text is taken to lie in `studies/` of a temporary copy of `models/`, so the usual
//! `model: "../luo2021.ron"` loads the shipped model; an input whose `model` path leaves that
//! copy is skipped, so that fuzzing never reads arbitrary files.

#![no_main]

use fem_model::model::parse_ron;
use follicle_fuzz::StudySpec;
use follicle_fuzz::{axes_are_small, sandbox, stays_inside};
use follicle_model::Study;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let sandbox = sandbox();
    let path = sandbox.models.join("studies").join("fuzz.ron");
    // The same parse `from_ron` starts with, to vet the model path first.
    let Ok(spec) = parse_ron::<StudySpec>(text, &path.display().to_string(), "Study") else { return };
    if !stays_inside(&path, &spec.model, &sandbox.root) || !axes_are_small(&spec) {
        return;
    }
    let Ok(study) = Study::from_ron(text, &path) else { return };
    if !study.points.is_empty() {
        // The global rayon pool (`None`): a pool per execution would cost more than the point.
        let _ = study.run_range(0..1, None, false);
    }
});
