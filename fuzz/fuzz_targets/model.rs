//! The model loader: `Model::from_ron_with::<Follicle>(text, path)` on any text, then (for a model that loads)
//! parameter evaluation, both static solves and the follicle post-processing. Errors are fine;
//! a panic, an abort or a hang is a finding.
//!
//! The text is taken to lie in a temporary copy of `models/` (so `extends: "luo2021.ron"` and
//! `Include(file: …)` find the shipped files); an input naming a file outside that copy is
//! skipped, so that fuzzing never reads arbitrary files.

#![no_main]

use fem_model::model::parse_ron;
use fem_model::{BcMethod, Model};
use follicle_fuzz::ModelSpec;
use follicle_fuzz::{chains_are_small, model_files_stay_inside, sandbox};
use follicle_model::Follicle;
use follicle_model::profile::FollicleResult;
use libfuzzer_sys::fuzz_target;

/// Largest model solved (DOFs): bigger ones only load, to keep executions fast.
const MAX_SOLVED_DOFS: usize = 2_000;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let sandbox = sandbox();
    let path = sandbox.models.join("fuzz.ron");
    let label = path.to_str().expect("a UTF-8 temporary folder");
    // The same parse `from_ron` starts with, to vet the file names first.
    let Ok(spec) = parse_ron::<ModelSpec>(text, label, "Model") else { return };
    if !model_files_stay_inside(&spec, &path, &sandbox.root) || !chains_are_small(&spec) {
        return;
    }
    let Ok(model) = Model::from_ron_with::<Follicle>(text, label) else { return };
    let Ok(_values) = model.evaluate(&[]) else { return };
    if model.dof_map().len() > MAX_SOLVED_DOFS {
        return;
    }
    for bc in [BcMethod::Penalty, BcMethod::Elimination] {
        if let Ok(solution) = model.solve(&[], bc)
            && follicle_model::sections::follicle(&model).is_some()
        {
            let _ = FollicleResult::try_new(&model, &solution);
        }
    }
});
