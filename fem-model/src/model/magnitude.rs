//! When the core reports a static solve as a mechanism, whether the cause is rather a value
//! beyond the range of f64: an element whose stiffness underflows to (nearly) zero, a penalty
//! lost in rounding next to the stiffness, or loads and prescribed values whose displacements
//! overflow. Runs on the error path only (a study's points pay nothing for it).

use fem_core::{ConstraintMethod, CoreError, Dof, Element, StaticSolution, StaticSolver};

use super::{Instance, Model};
use crate::error::ModelError;

impl Model {
    /// The error for `e`, a failed static solve of `instance` (assembled stiffness values `k`,
    /// constraints imposed by `method`): a magnitude problem if one explains a reported
    /// mechanism, otherwise [`Model::core_error`].
    pub(super) fn explain_failure(
        &self,
        e: CoreError,
        instance: &Instance,
        k: &[f64],
        method: ConstraintMethod,
    ) -> ModelError {
        if let CoreError::SingularSystem { dofs } = &e
            && let Some(found) = self
                .underflowing_element(instance, dofs)
                .or_else(|| self.lost_penalty(instance, k, method))
                .or_else(|| self.overflowing_rhs(instance, k, method))
        {
            return found;
        }
        self.core_error(e)
    }

    /// The first element on the mechanism's `dofs` whose stiffness is at most subnormal
    /// (below 2.2e-308) although its values are not simply zero: an underflow, not a missing
    /// support.
    fn underflowing_element(&self, instance: &Instance, dofs: &[Dof]) -> Option<ModelError> {
        for (i, element) in instance.elements.iter().enumerate() {
            if !element.dofs().iter().any(|d| dofs.contains(d)) {
                continue;
            }
            let n = element.dofs().len();
            let mut ke = vec![0.0; n * n];
            element.stiffness_into(&mut ke);
            let largest = ke.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            if largest >= f64::MIN_POSITIVE {
                continue;
            }
            let fields: Vec<(&str, f64)> =
                self.elements[i].compiled.fields.iter().map(|(f, e)| (*f, e.eval(&instance.parameters))).collect();
            let subnormal = |v: f64| v != 0.0 && v.abs() < f64::MIN_POSITIVE;
            // A zero value (a spring of k = 0) gives a zero stiffness honestly: a mechanism.
            if !(largest > 0.0 || fields.iter().any(|(_, v)| subnormal(*v)) || fields.iter().all(|(_, v)| *v != 0.0)) {
                continue;
            }
            let values: Vec<String> = fields.iter().map(|(f, v)| format!("{f} = {}", fem_core::Compact(*v))).collect();
            return Some(self.invalid(
                self.labels.elements[i].clone(),
                format!(
                    "its stiffness underflows f64: its largest entry is {} (the smallest normal f64 is \
                     2.2e-308; below it products lose their digits or round to 0), so it holds nothing and the \
                     solve would report a mechanism; its values are {}{}; check them (an exponent typo?) or \
                     rescale the model's units",
                    fem_core::Compact(largest),
                    values.join(", "),
                    self.reads(self.elements[i].compiled.fields.iter().map(|(_, e)| e)),
                ),
            ));
        }
        None
    }

    /// The model's penalty β when it is below f64's precision relative to the stiffness at a
    /// constrained DOF: adding it changes nothing, so the constraints hold nothing.
    fn lost_penalty(&self, instance: &Instance, k: &[f64], method: ConstraintMethod) -> Option<ModelError> {
        let (ConstraintMethod::Penalty { beta }, Some(_)) = (method, instance.penalty) else { return None };
        let pattern = self.assembler.pattern();
        let (dof, stiffness) = self
            .constraints
            .iter()
            .filter_map(|c| {
                let j = self.map.index(c.dof)?;
                Some((c.dof, k[pattern.position(j, j)?].abs()))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        if beta >= f64::EPSILON * stiffness {
            return None;
        }
        Some(self.invalid(
            "penalty".into(),
            format!(
                "β = {} N/m is lost in rounding next to the stiffness it is added to ({} at {}; \
                 β below 2.2e-16 times it changes nothing in f64), so the constraints hold nothing and the solve \
                 would report a mechanism; use a penalty of about {:e} times the largest stiffness (remove \
                 `penalty` for that default) or --bc elimination",
                fem_core::Compact(beta),
                fem_core::Compact(stiffness),
                self.dof_name(dof),
                super::DEFAULT_PENALTY_FACTOR
            ),
        ))
    }

    /// Loads and prescribed values whose solution overflows f64: the solve fails as given but
    /// succeeds with them scaled down (a linear solve scales with them), so the system itself
    /// is sound.
    fn overflowing_rhs(&self, instance: &Instance, k: &[f64], method: ConstraintMethod) -> Option<ModelError> {
        let scale = instance.loads.iter().chain(&instance.prescribed).fold(0.0_f64, |m, v| m.max(v.abs()));
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        let loads: Vec<f64> = instance.loads.iter().map(|v| v / scale).collect();
        let prescribed: Vec<f64> = instance.prescribed.iter().map(|v| v / scale).collect();
        let dofs: Vec<Dof> = self.constraints.iter().map(|c| c.dof).collect();
        let mut solver = StaticSolver::try_new(&self.map, self.assembler.pattern().clone(), &dofs, method).ok()?;
        let mut out = StaticSolution::default();
        solver.solve_elements_into(&self.assembler, &instance.elements, k, &loads, &prescribed, &mut out).ok()?;
        let peak = out.displacements.iter().chain(&out.reactions).fold(0.0_f64, |m, v| m.max(v.abs()));
        // In decades: the product itself is what overflows.
        let exponent = (peak.log10() + scale.log10()).floor();
        let what = if exponent >= 308.0 {
            format!(
                "the displacements or reactions it gives would reach about 1e{exponent} (in m, rad, N or N·m), \
                 beyond 1.8e308, the largest f64"
            )
        } else {
            // The results fit, but β ū (the penalty's load) does not.
            "the penalty's load β·ū it makes exceeds 1.8e308, the largest f64, although the results would \
             not (use --bc elimination, or a smaller value)"
                .to_string()
        };
        let (location, value, reads) = self.largest_rhs(instance, scale);
        Some(self.invalid(
            location,
            format!(
                "the value {value}{reads} overflows f64 in the solve: {what}; \
                 this is not a mechanism (the model solves with the loads and prescribed values scaled down); \
                 check the value or rescale the model's units",
                value = fem_core::Compact(value),
            ),
        ))
    }

    /// The load or prescribed value of largest magnitude: its label, value and " (reads …)";
    /// `scale` is the largest entry of the load vector and prescribed values.
    fn largest_rhs(&self, instance: &Instance, scale: f64) -> (String, f64, String) {
        // Unless a nodal load or a constraint matches it, it comes from a distributed load.
        let mut best = ("loads (distributed or self-weight)".to_string(), 0.0_f64, String::new());
        for (i, (_, expr, _)) in self.loads.iter().enumerate() {
            let v = expr.eval(&instance.parameters);
            if v.abs() > best.1.abs() {
                best = (format!("{} field value", self.labels.loads[i]), v, self.reads([expr]));
            }
        }
        for (i, c) in self.constraints.iter().enumerate() {
            let v = instance.prescribed[i];
            if v.abs() > best.1.abs() {
                best = (format!("{} field value", self.labels.constraints[i]), v, self.reads([&c.value]));
            }
        }
        if best.1.abs() < scale {
            best.1 = scale;
        }
        best
    }

    /// " (reads E, r)": the parameters the expressions read, or nothing.
    fn reads<'e>(&self, exprs: impl IntoIterator<Item = &'e crate::expr::Expr>) -> String {
        let mut names = Vec::new();
        for e in exprs {
            e.indices(&mut |k| names.push(self.params.list()[k].name.clone()));
        }
        names.sort();
        names.dedup();
        if names.is_empty() { String::new() } else { format!(" (reads {})", names.join(", ")) }
    }
}
