//! [`Follicle`]: the follicle as a plugin of the generic layer.

use std::fmt::Write as _;

use fem_model::plugin::{ModalView, Plugin, Probe, SolveExtras};
use fem_model::study::Study;
use fem_model::{Instance, Model, ModelError, Solution};

use crate::probe::FollicleProbe;
use crate::profile::{FollicleResult, profile_csv, profile_figure};
use crate::sections::{FollicleSections, follicle, follicle_depths, follicles};
use crate::study::FollicleStudy;
use crate::study_spec::{EntranceComponent, FigureSpec, OutputSpec, RComponent, RuleSpec};

/// The follicle plugin: `follicle`/`follicles` sections, r-based outputs, rules and figures.
#[derive(Debug, Clone, Copy, Default)]
pub struct Follicle;

impl Plugin for Follicle {
    const COMMAND: &'static str = "follicle";
    const DEFAULT_MODEL: Option<&'static str> = Some("models/luo2021.ron");
    type Sections = FollicleSections;
    type Output = OutputSpec;
    type Rule = RuleSpec;
    type Figure = FigureSpec;
    type Study = FollicleStudy;

    fn attach(sections: FollicleSections, model: &mut Model) -> Result<(), ModelError> {
        crate::sections::attach(sections, model)
    }

    fn solve_extras(model: &Model, solution: &Solution) -> Result<SolveExtras, ModelError> {
        let mut extras = SolveExtras::default();
        let all = follicles(model);
        if all.is_empty() {
            return Ok(extras);
        }
        let results =
            (0..all.len()).map(|i| FollicleResult::try_new_for(model, solution, i)).collect::<Result<Vec<_>, _>>()?;
        let main = &results[0];
        let json = serde_json::to_value(main).expect("serializable");
        if let serde_json::Value::Object(map) = json {
            extras.json.extend(map);
        }
        extras.json.insert("r_rs".into(), serde_json::json!(main.r_rs));
        if results.len() > 1 {
            extras.json.insert("follicles".into(), serde_json::to_value(&results[1..]).expect("serializable"));
        }
        extras.files.push(("profile.csv".into(), profile_csv(main)));
        extras.figures.push(("r_profile".into(), profile_figure(model, main)));
        if let Some(fig) = crate::space_figures::transverse_figure(model, main) {
            extras.figures.push(("r_profile_transverse".into(), fig));
        }
        for f in &results[1..] {
            extras.files.push((format!("profile_{}.csv", f.name), profile_csv(f)));
            extras.figures.push((format!("r_profile_{}", f.name), profile_figure(model, f)));
        }
        extras.text = summary(&results);
        // The load the shaft passes into the follicle, for models pressed by a contact.
        if !model.contacts().is_empty()
            && let Some(e) = crate::entrance::entrance(model, solution)
        {
            let _ = writeln!(
                extras.text,
                "shaft load on the follicle at the entrance {} (element {}): Fx = {:+.6e} N, Fy = {:+.6e} N, \
                 M = {:+.6e} N·m",
                e.node, e.element, e.force[0], e.force[1], e.moment
            );
            extras.json.insert("entrance".into(), serde_json::to_value(&e).expect("serializable"));
        }
        Ok(extras)
    }

    fn probe(model: &Model, instance: &Instance) -> Result<Option<Box<dyn Probe>>, ModelError> {
        match follicle(model) {
            Some(_) => Ok(Some(Box::new(FollicleProbe::try_new(model, instance)?))),
            None => Ok(None),
        }
    }

    fn modal_view(model: &Model, instance: &Instance) -> Option<ModalView> {
        let f = follicle(model)?;
        let markers = follicle_depths(model, 0, &instance.parameters).map(|(_, l)| l).unwrap_or_default();
        // The whisker chain, continued along beams past the entrance (a free shaft outside the
        // follicle often dominates the modes).
        let mut nodes = f.whisker.clone();
        let beams: Vec<[fem_core::NodeId; 2]> = model.elements().iter().filter_map(|e| e.positioned_nodes()).collect();
        while let Some(&last) = nodes.last() {
            let x = instance.node_x[last.0];
            let next = beams.iter().find_map(|&[a, b]| (a == last && instance.node_x[b.0] > x).then_some(b));
            match next {
                Some(b) if !nodes.contains(&b) => nodes.push(b),
                _ => break,
            }
        }
        Some(ModalView { nodes, markers, x_label: "depth from follicle base x (mm)".into() })
    }

    fn output_column(output: &OutputSpec) -> Option<(String, String)> {
        match output {
            OutputSpec::R { name, component: RComponent::Angle, .. } => Some((name.clone(), "rad".into())),
            OutputSpec::R { name, .. } => Some((name.clone(), "m".into())),
            OutputSpec::Entrance { name, component: EntranceComponent::Moment } => Some((name.clone(), "N·m".into())),
            OutputSpec::Entrance { name, .. } => Some((name.clone(), "N".into())),
            OutputSpec::Shape | OutputSpec::Profiles { .. } => None,
        }
    }

    fn study(
        study: &Study<Self>,
        outputs: Vec<(usize, OutputSpec)>,
        rules: Vec<RuleSpec>,
        figures: Vec<FigureSpec>,
    ) -> Result<FollicleStudy, ModelError> {
        FollicleStudy::try_new(study, outputs, rules, figures)
    }
}

fn summary(results: &[FollicleResult]) -> String {
    let mut s = String::new();
    let f = &results[0];
    let _ = writeln!(s, "\nrelative displacement at the RS (x = {:.3} mm): r = {:+.3} µm", f.x_rs * 1e3, f.r_rs * 1e6);
    let _ = writeln!(s, "  (positive: the whisker moves opposite to the deflection)");
    if let Some(t) = &f.transverse {
        let _ = writeln!(
            s,
            "  in space, r is read along the direction {:.3} deg about x from +y; across it r = {:+.3} µm, \
             |r| = {:.3} µm at {:+.3} deg",
            t.direction.to_degrees(),
            t.r_rs_across * 1e6,
            t.r_rs_magnitude * 1e6,
            t.r_rs_angle.to_degrees()
        );
    }
    let _ = writeln!(
        s,
        "shape of r(x): {} ({} sign change{} on [0, 0.95 L))",
        f.shape,
        f.sign_changes,
        if f.sign_changes == 1 { "" } else { "s" }
    );
    if results.len() > 1 {
        let _ = writeln!(s, "\nfurther follicles (µm; wall f at the base and the apex)");
    }
    for f in &results[1..] {
        let (f0, f1) = (f.profile.f[0], f.profile.f[f.profile.f.len() - 1]);
        let _ = writeln!(
            s,
            "  {:<6} r(RS) = {:+.6} µm   f(base) = {:+.4} µm   f(apex) = {:+.4} µm   shape {}",
            f.name,
            f.r_rs * 1e6,
            f0 * 1e6,
            f1 * 1e6,
            f.shape
        );
    }
    s
}
