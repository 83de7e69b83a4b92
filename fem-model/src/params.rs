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
///
/// There is no limit on the number of parameters: building the table, ordering it and
/// evaluating it take time linear in the number of parameters plus references, and nothing
/// recurses per parameter (a chain p1 = p0 + 1, p2 = p1 + 1, … of 10⁵ is fine). Each
/// expression is bounded by [`crate::expr::MAX_EXPR_LEN`] and [`crate::expr::MAX_DEPTH`].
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
        ValueSpec::Text(t) => Expr::parse(t).map_err(|e| format!("cannot parse `{}`: {e}", quote(t)))?,
    };
    expr.resolve(lookup).map_err(|name| {
        let known = known();
        let known: Vec<&str> = known.iter().map(String::as_str).collect();
        format!(
            "`{}` refers to an unknown parameter `{}`; known parameters: {}",
            quote(&value.text()),
            quote(&name),
            abbreviate(&known, ", ", 20, 0)
        )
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
        self.set_overrides(overrides, values)?;
        for &i in &self.order {
            // Overrides are a handful: a scan beats a lookup table.
            if !overrides.iter().any(|&(j, _)| j == i) {
                values[i] = self.value_of(i, values)?;
            }
        }
        Ok(())
    }

    /// As [`Parameters::evaluate_into`] from point to point of a sweep: while the overrides
    /// name the same parameters as at the last call with `state`, only those that depend on
    /// them are evaluated again (the others keep their values in `values`); the same values
    /// and errors as a full evaluation.
    pub fn evaluate_incremental(
        &self,
        overrides: &[(usize, f64)],
        state: &mut Incremental,
        values: &mut Vec<f64>,
    ) -> Result<(), ParameterError> {
        let same = state.valid
            && values.len() == self.list.len()
            && state.indices.len() == overrides.len()
            && state.indices.iter().zip(overrides).all(|(&a, &(b, _))| a == b);
        // Valid again only once this call succeeds.
        state.valid = false;
        if !same {
            self.evaluate_into(overrides, values)?;
            state.indices.clear();
            state.indices.extend(overrides.iter().map(|&(i, _)| i));
            let marked = self.dependents(&state.indices);
            state.changing.clear();
            state.changing.extend(self.order.iter().copied().filter(|&i| marked[i] && !state.indices.contains(&i)));
        } else {
            self.set_overrides(overrides, values)?;
            for &i in &state.changing {
                values[i] = self.value_of(i, values)?;
            }
        }
        state.valid = true;
        Ok(())
    }

    fn set_overrides(&self, overrides: &[(usize, f64)], values: &mut [f64]) -> Result<(), ParameterError> {
        for &(i, v) in overrides {
            if !v.is_finite() {
                return Err(ParameterError {
                    name: self.list[i].name.clone(),
                    message: format!("override value {v} is not a finite number"),
                });
            }
            values[i] = v;
        }
        Ok(())
    }

    /// Parameter `i` from the `values` of the ones it uses; an error unless finite.
    fn value_of(&self, i: usize, values: &[f64]) -> Result<f64, ParameterError> {
        let v = self.list[i].expr.eval(values);
        if v.is_finite() {
            return Ok(v);
        }
        Err(ParameterError {
            name: self.list[i].name.clone(),
            message: format!(
                "`{}` evaluates to {v} (a division by zero or an invalid function argument?); change it or the \
                 parameters it uses",
                self.list[i].text
            ),
        })
    }
}

/// What [`Parameters::evaluate_incremental`] keeps between calls: the overridden parameters
/// and, in evaluation order, the others that depend on them.
#[derive(Debug, Clone, Default)]
pub struct Incremental {
    indices: Vec<usize>,
    changing: Vec<usize>,
    valid: bool,
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_alphabetic() || c == '_') && chars.all(|c| c.is_alphanumeric() || c == '_')
}

/// Topological order of the parameters (each after the ones it uses), or the cycle found.
///
/// A depth-first search with an explicit path stack rather than recursion, so that a chain of
/// any length (p1 = p0 + 1, p2 = p1 + 1, …) cannot overflow the call stack; linear in the number
/// of parameters plus references. It visits in the same order as the recursive search it
/// replaces, so the evaluation order (and thus every result) is unchanged.
fn dependency_order(list: &[Parameter]) -> Result<Vec<usize>, ParameterError> {
    let n = list.len();
    // Flat adjacency: the dependencies of parameter i are deps[first[i]..first[i + 1]].
    let mut first = Vec::with_capacity(n + 1);
    let mut deps = Vec::new();
    first.push(0);
    for p in list {
        p.expr.indices(&mut |i| deps.push(i));
        first.push(deps.len());
    }
    const UNVISITED: u8 = 0;
    const ON_PATH: u8 = 1;
    const DONE: u8 = 2;
    let mut state = vec![UNVISITED; n];
    let mut order = Vec::with_capacity(n);
    // The current path from a root: (parameter, index into `deps` of the next dependency to visit).
    let mut path: Vec<(usize, usize)> = Vec::new();
    for root in 0..n {
        if state[root] != UNVISITED {
            continue;
        }
        state[root] = ON_PATH;
        path.push((root, first[root]));
        while let Some((i, next)) = path.last_mut() {
            let i = *i;
            if *next == first[i + 1] {
                state[i] = DONE;
                order.push(i);
                path.pop();
                continue;
            }
            let d = deps[*next];
            *next += 1;
            match state[d] {
                UNVISITED => {
                    state[d] = ON_PATH;
                    path.push((d, first[d]));
                }
                ON_PATH => {
                    let start = path.iter().position(|&(s, _)| s == d).unwrap_or(0);
                    let cycle: Vec<&str> = path[start..]
                        .iter()
                        .map(|&(s, _)| list[s].name.as_str())
                        .chain([list[d].name.as_str()])
                        .collect();
                    return Err(ParameterError {
                        name: list[d].name.clone(),
                        message: format!(
                            "circular definition {}; define one of them by a number",
                            abbreviate(&cycle, " -> ", 5, 4)
                        ),
                    });
                }
                _ => {}
            }
        }
    }
    Ok(order)
}

/// Joins `items` with `sep`, keeping only the first `head` and the last `tail` of a long list, so
/// that a message about a generated table of 10⁵ parameters stays readable.
fn abbreviate(items: &[&str], sep: &str, head: usize, tail: usize) -> String {
    if items.len() <= head + tail + 1 {
        return items.join(sep);
    }
    let mut out = format!("{}{sep}… ({} more)", items[..head].join(sep), items.len() - head - tail);
    if tail > 0 {
        out.push_str(&format!(" …{sep}{}", items[items.len() - tail..].join(sep)));
    }
    out
}

/// `text` for an error message: as is when short, else its start and its length (the error's
/// column locates the problem).
fn quote(text: &str) -> String {
    const SHOWN: usize = 60;
    match text.char_indices().nth(SHOWN) {
        None => text.to_string(),
        Some((end, _)) => format!("{}… ({} characters)", &text[..end], text.chars().count()),
    }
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

    /// From point to point of a sweep, the incremental evaluation gives the full evaluation's
    /// values bit for bit and its errors, and a change of the overridden set starts afresh.
    #[test]
    fn incremental_evaluation_equals_the_full_one() {
        let p = Parameters::try_new(&[
            spec("k5", "k_ext / (1 + ratio)"),
            spec("k_ext", "1e4"),
            spec("ratio", "7 / 3"),
            spec("k6", "k_ext - k5"),
            spec("inv", "1 / (ratio - 2)"),
            spec("fixed", "sqrt(2) * 3"),
        ])
        .unwrap();
        let mut state = Incremental::default();
        let mut values = Vec::new();
        let points: [&[(usize, f64)]; 6] =
            [&[(1, 2e4)], &[(1, 3e4)], &[(1, 2e4), (2, 0.5)], &[(1, 1e3), (2, 4.0)], &[(2, 2.0)], &[(2, 3.0)]];
        for overrides in points {
            let full = p.evaluate(overrides);
            let incremental = p.evaluate_incremental(overrides, &mut state, &mut values).map(|()| values.clone());
            match (full, incremental) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(
                        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                    )
                }
                (Err(a), Err(b)) => assert_eq!((a.name, a.message), (b.name, b.message)),
                (a, b) => panic!("{overrides:?}: full {a:?}, incremental {b:?}"),
            }
        }
        // ratio = 2 divides by zero in `inv` (the fifth point): the error, and afterwards the
        // values of a full evaluation again.
        assert!(p.evaluate(&[(2, 2.0)]).is_err());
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
        let e = Parameters::try_new(&[spec("a", "a * 2")]).unwrap_err();
        assert!(e.message.contains("circular definition a -> a;"), "{}", e.message);
    }

    /// p0 = 1, p1 = p0 + 1, …: the shape that overflowed the recursive dependency search.
    fn chain(n: usize) -> Vec<ParameterSpec> {
        (0..n).map(|i| spec(&format!("p{i}"), &if i == 0 { "1".into() } else { format!("p{} + 1", i - 1) })).collect()
    }

    #[test]
    fn a_chain_of_1e5_parameters_resolves_in_order() {
        let n = 100_000;
        // Listed last to first, so that the order differs from the file order throughout.
        let mut specs = chain(n);
        specs.reverse();
        let p = Parameters::try_new(&specs).unwrap();
        let v = p.evaluate(&[]).unwrap();
        let last = p.index(&format!("p{}", n - 1)).unwrap();
        // Sums of small integers are exact.
        assert_eq!(v[last], n as f64);
        let first = p.index("p0").unwrap();
        let v = p.evaluate(&[(first, 10.0)]).unwrap();
        assert_eq!(v[last], (n + 9) as f64);
        let marked = p.dependents(&[p.index("p50000").unwrap()]);
        assert_eq!(marked.iter().filter(|&&m| m).count(), n - 50_000);
        assert!(!marked[first] && marked[last]);
    }

    #[test]
    fn a_cycle_through_1e5_parameters_is_reported_briefly() {
        let n = 100_000;
        let mut specs = chain(n);
        specs[0] = spec("p0", &format!("p{} + 1", n - 1));
        let e = Parameters::try_new(&specs).unwrap_err();
        assert_eq!(e.name, "p0");
        assert!(
            e.message.starts_with("circular definition p0 -> p99999 -> p99998 -> p99997 -> p99996 -> …"),
            "{}",
            e.message
        );
        assert!(e.message.contains("(99992 more) … -> p3 -> p2 -> p1 -> p0;"), "{}", e.message);
        assert!(e.message.len() < 200, "{}", e.message);
    }

    #[test]
    fn long_texts_and_name_lists_are_abbreviated_in_messages() {
        let mut specs = chain(1000);
        specs.push(spec("bad", &format!("{} + nope", vec!["p0"; 500].join(" + "))));
        let e = Parameters::try_new(&specs).unwrap_err();
        assert_eq!(e.name, "bad");
        assert!(e.message.contains("unknown parameter `nope`"), "{}", e.message);
        assert!(e.message.contains("(2504 characters)") && e.message.contains("p19, … (981 more)"), "{}", e.message);
        assert!(e.message.len() < 400, "{}", e.message);
        let e = Parameters::try_new(&[spec("deep", &format!("{}1", "(".repeat(100)))]).unwrap_err();
        assert!(e.message.contains("MAX_DEPTH") && e.message.contains("(101 characters)"), "{}", e.message);
    }
}
