//! Named parameters: parsing, dependency order and evaluation with overrides.

use std::collections::HashMap;

use crate::expr::Expr;
use crate::spec::{ParameterSpec, ValueSpec};

/// One parameter of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name used in expressions and overrides.
    pub name: String,
    /// Unit as written in the file.
    pub unit: String,
    /// Where the value comes from.
    pub source: String,
    /// The expression text as written.
    pub text: String,
    expr: Expr,
}

/// The parameter table of a model, with a dependency order for evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameters {
    list: Vec<Parameter>,
    lookup: HashMap<String, usize>,
    order: Vec<usize>,
}

/// A parameter-table problem, located by parameter name.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterError {
    /// The parameter concerned.
    pub name: String,
    /// What is wrong and how to fix it.
    pub message: String,
}

/// Parses a [`ValueSpec`] and resolves its names against `lookup`; `known` lists names for the
/// error message.
pub fn compile_value(
    value: &ValueSpec,
    lookup: &impl Fn(&str) -> Option<usize>,
    known: &dyn Fn() -> Vec<String>,
) -> Result<Expr, String> {
    let expr = match value {
        ValueSpec::Number(v) => Expr::Number(*v),
        ValueSpec::Text(t) => Expr::parse(t).map_err(|e| format!("cannot parse `{t}`: {e}"))?,
    };
    expr.resolve(lookup).map_err(|name| {
        format!("`{}` refers to an unknown parameter `{name}`; known parameters: {}", value.text(), known().join(", "))
    })
}

impl Parameters {
    /// Builds the table: unique names, parsable expressions, known references, no cycles.
    pub fn try_new(specs: &[ParameterSpec]) -> Result<Self, ParameterError> {
        let mut lookup = HashMap::new();
        for (i, p) in specs.iter().enumerate() {
            if !is_identifier(&p.name) {
                return Err(ParameterError {
                    name: p.name.clone(),
                    message:
                        "a parameter name must start with a letter or `_` and contain only letters, digits and `_`"
                            .into(),
                });
            }
            if p.name == "pi" {
                return Err(ParameterError { name: p.name.clone(), message: "`pi` is a built-in constant".into() });
            }
            if lookup.insert(p.name.clone(), i).is_some() {
                return Err(ParameterError {
                    name: p.name.clone(),
                    message: "defined twice; give each parameter a unique name".into(),
                });
            }
        }
        let names: Vec<String> = specs.iter().map(|p| p.name.clone()).collect();
        let mut list = Vec::with_capacity(specs.len());
        for p in specs {
            let expr = compile_value(&p.value, &|n| lookup.get(n).copied(), &|| names.clone())
                .map_err(|message| ParameterError { name: p.name.clone(), message })?;
            list.push(Parameter {
                name: p.name.clone(),
                unit: p.unit.clone(),
                source: p.source.clone(),
                text: p.value.text(),
                expr,
            });
        }
        let order = dependency_order(&list)?;
        Ok(Self { list, lookup, order })
    }

    /// The parameters in file order.
    pub fn list(&self) -> &[Parameter] {
        &self.list
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Index of a parameter by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.lookup.get(name).copied()
    }

    /// All names, in file order.
    pub fn names(&self) -> Vec<String> {
        self.list.iter().map(|p| p.name.clone()).collect()
    }

    /// Evaluates every parameter; `overrides` (index, value) replace a parameter's expression by a
    /// number, and everything that depends on it follows.
    pub fn evaluate(&self, overrides: &[(usize, f64)]) -> Result<Vec<f64>, ParameterError> {
        let mut values = Vec::new();
        self.evaluate_into(overrides, &mut values)?;
        Ok(values)
    }

    /// Which parameters change when those in `varied` do: `varied` and every parameter whose
    /// expression uses one of them, directly or through others.
    pub fn dependents(&self, varied: &[usize]) -> Vec<bool> {
        let mut marked = vec![false; self.list.len()];
        for &i in varied {
            marked[i] = true;
        }
        // The evaluation order lists each parameter after the ones it uses.
        for &i in &self.order {
            let mut uses = false;
            self.list[i].expr.indices(&mut |j| uses |= marked[j]);
            marked[i] |= uses;
        }
        marked
    }

    /// As [`Parameters::evaluate`], refilling `values` in place (no allocation once it has grown).
    pub fn evaluate_into(&self, overrides: &[(usize, f64)], values: &mut Vec<f64>) -> Result<(), ParameterError> {
        values.clear();
        values.resize(self.list.len(), f64::NAN);
        for &(i, v) in overrides {
            if !v.is_finite() {
                return Err(ParameterError {
                    name: self.list[i].name.clone(),
                    message: format!("override value {v} is not a finite number"),
                });
            }
            values[i] = v;
        }
        for &i in &self.order {
            // Overrides are a handful: a scan beats a lookup table.
            if overrides.iter().any(|&(j, _)| j == i) {
                continue;
            }
            let v = self.list[i].expr.eval(values);
            if !v.is_finite() {
                return Err(ParameterError {
                    name: self.list[i].name.clone(),
                    message: format!(
                        "`{}` evaluates to {v} (a division by zero or an invalid function argument?); change it or \
                         the parameters it uses",
                        self.list[i].text
                    ),
                });
            }
            values[i] = v;
        }
        Ok(())
    }
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_alphabetic() || c == '_') && chars.all(|c| c.is_alphanumeric() || c == '_')
}

/// Topological order of the parameters (each after the ones it uses), or the cycle found.
fn dependency_order(list: &[Parameter]) -> Result<Vec<usize>, ParameterError> {
    let n = list.len();
    let graph: Vec<Vec<usize>> = list
        .iter()
        .map(|p| {
            let mut d = Vec::new();
            p.expr.indices(&mut |i| d.push(i));
            d
        })
        .collect();
    // 0 = unvisited, 1 = on the stack, 2 = done.
    let mut state = vec![0u8; n];
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<usize> = Vec::new();
    fn visit(
        i: usize,
        graph: &[Vec<usize>],
        state: &mut [u8],
        stack: &mut Vec<usize>,
        order: &mut Vec<usize>,
        list: &[Parameter],
    ) -> Result<(), ParameterError> {
        match state[i] {
            2 => return Ok(()),
            1 => {
                let start = stack.iter().position(|&s| s == i).unwrap_or(0);
                let mut cycle: Vec<String> = stack[start..].iter().map(|&s| list[s].name.clone()).collect();
                cycle.push(list[i].name.clone());
                return Err(ParameterError {
                    name: list[i].name.clone(),
                    message: format!("circular definition {}; define one of them by a number", cycle.join(" -> ")),
                });
            }
            _ => {}
        }
        state[i] = 1;
        stack.push(i);
        for &d in &graph[i] {
            visit(d, graph, state, stack, order, list)?;
        }
        stack.pop();
        state[i] = 2;
        order.push(i);
        Ok(())
    }
    for i in 0..n {
        visit(i, &graph, &mut state, &mut stack, &mut order, list)?;
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(name: &str, value: &str) -> ParameterSpec {
        ParameterSpec {
            name: name.into(),
            value: ValueSpec::Text(value.into()),
            unit: "-".into(),
            source: String::new(),
        }
    }

    #[test]
    fn dependent_parameters_follow_overrides() {
        let p = Parameters::try_new(&[spec("k5", "k_ext / (1 + ratio)"), spec("k_ext", "1e4"), spec("ratio", "7 / 3")])
            .unwrap();
        let v = p.evaluate(&[]).unwrap();
        assert!((v[0] - 3000.0).abs() < 1e-9);
        let v = p.evaluate(&[(1, 2e4)]).unwrap();
        assert!((v[0] - 6000.0).abs() < 1e-9);
    }

    #[test]
    fn cycles_unknown_names_and_division_by_zero_are_reported() {
        let e = Parameters::try_new(&[spec("a", "b + 1"), spec("b", "2 * a")]).unwrap_err();
        assert!(e.message.contains("a -> b -> a"), "{}", e.message);
        let e = Parameters::try_new(&[spec("a", "c")]).unwrap_err();
        assert!(e.message.contains("unknown parameter `c`"), "{}", e.message);
        let p = Parameters::try_new(&[spec("a", "1"), spec("b", "1 / (a - 1)")]).unwrap();
        let e = p.evaluate(&[]).unwrap_err();
        assert_eq!(e.name, "b");
        let e = Parameters::try_new(&[spec("a", "1"), spec("a", "2")]).unwrap_err();
        assert!(e.message.contains("twice"));
    }
}
