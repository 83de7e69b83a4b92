//! The expression parser and evaluator (`follicle_model::expr`), checked against a reference.
//!
//! Any text: parsing must not crash, and an accepted expression must evaluate, whatever values
//! its parameters have. Beyond "no crash", the compiled program is compared with a direct
//! recursive-descent evaluator of the grammar in the module documentation (same precedence,
//! same operations in the same order, so the same IEEE result): the two must accept the same
//! texts and agree on the value. The reference recurses, so it only runs within a depth the
//! stack easily holds; texts the parser refuses for a limit are not compared.

#![no_main]

use fem_model::expr::{Expr, MAX_DEPTH, MAX_EXPR_LEN, Op};
use libfuzzer_sys::fuzz_target;

/// Values given to parameter names, picked by the name's length: ordinary and extreme ones.
const VALUES: [f64; 7] = [1.5, -2.0, 0.0, 1e308, 1e-320, -0.0, 7.0];

fn value_of(name: &str) -> f64 {
    VALUES[name.chars().count() % VALUES.len()]
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let parsed = Expr::parse(&text);
    let reference = Reference::eval(&text);
    let expr = match parsed {
        Ok(expr) => expr,
        Err(e) => {
            let message = e.to_string();
            let limit = message.contains("MAX_DEPTH") || message.contains("MAX_EXPR_LEN");
            assert!(!message.is_empty());
            if limit {
                assert!(message.contains("column"), "{message}");
            } else if let Some(Ok(v)) = reference {
                panic!("the parser refuses {text:?} ({message}), the reference evaluates it to {v}");
            }
            return;
        }
    };
    assert!(text.chars().count() <= MAX_EXPR_LEN);
    // Every name gets an index; names in order of appearance, each occurrence listed.
    let names: Vec<String> = expr.names().into_iter().map(String::from).collect();
    let values: Vec<f64> = names.iter().map(|n| value_of(n)).collect();
    let resolved = expr.resolve(&|n| names.iter().position(|m| m == n)).expect("all names known");
    let mut reads = 0;
    resolved.indices(&mut |i| {
        assert!(i < values.len());
        reads += 1;
    });
    assert_eq!(reads, names.len(), "{text:?}");
    let v = resolved.eval(&values);
    match reference {
        Some(Ok(r)) => assert!(same(v, r), "{text:?}: compiled {v:e}, reference {r:e}"),
        Some(Err(())) => panic!("the parser accepts {text:?} (= {v}), the reference refuses it"),
        None => {}
    }
    // Composition: (e) - (e) through `Expr::binary`, as model code builds expressions.
    let twice = Expr::binary(Op::Sub, resolved.clone(), resolved);
    #[allow(clippy::eq_op, reason = "v − v is the expected value: 0, or NaN for a NaN or infinite v")]
    let expected = v - v;
    assert!(same(twice.eval(&values), expected), "{text:?}");
});

/// Equal, counting every NaN as equal (which NaN an operation returns is not specified).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Sym(char),
}

/// A direct evaluator of the documented grammar:
/// `sum := product (('+'|'-') product)*`, `product := signed (('*'|'/') signed)*`,
/// `signed := ('-'|'+') signed | power`, `power := atom ('^' signed)?`,
/// `atom := number | name | name '(' sum ')' | '(' sum ')'`.
struct Reference {
    toks: Vec<Tok>,
    pos: usize,
    depth: usize,
}

/// Deep enough for every text the parser accepts (at most MAX_DEPTH levels, and a sign run
/// counts once there but once per sign here), shallow enough for the fuzzer's stack.
const REFERENCE_DEPTH: usize = 16 * MAX_DEPTH;

#[derive(Debug)]
enum Fail {
    Syntax,
    TooDeep,
}

impl Reference {
    /// `None` when the text nests too deep for the reference or is too long to be compared.
    fn eval(text: &str) -> Option<Result<f64, ()>> {
        if text.chars().count() > MAX_EXPR_LEN {
            return None;
        }
        let Some(toks) = lex(text) else { return Some(Err(())) };
        let mut r = Reference { toks, pos: 0, depth: 0 };
        match r.sum() {
            Ok(v) if r.pos == r.toks.len() => Some(Ok(v)),
            Ok(_) | Err(Fail::Syntax) => Some(Err(())),
            Err(Fail::TooDeep) => None,
        }
    }

    fn eat(&mut self, c: char) -> bool {
        let hit = self.toks.get(self.pos) == Some(&Tok::Sym(c));
        self.pos += usize::from(hit);
        hit
    }

    fn deeper(&mut self) -> Result<(), Fail> {
        self.depth += 1;
        if self.depth > REFERENCE_DEPTH { Err(Fail::TooDeep) } else { Ok(()) }
    }

    fn sum(&mut self) -> Result<f64, Fail> {
        let mut v = self.product()?;
        loop {
            if self.eat('+') {
                v += self.product()?;
            } else if self.eat('-') {
                v -= self.product()?;
            } else {
                return Ok(v);
            }
        }
    }

    fn product(&mut self) -> Result<f64, Fail> {
        let mut v = self.signed()?;
        loop {
            if self.eat('*') {
                v *= self.signed()?;
            } else if self.eat('/') {
                v /= self.signed()?;
            } else {
                return Ok(v);
            }
        }
    }

    fn signed(&mut self) -> Result<f64, Fail> {
        self.deeper()?;
        let v = if self.eat('-') {
            -self.signed()?
        } else if self.eat('+') {
            self.signed()?
        } else {
            self.power()?
        };
        self.depth -= 1;
        Ok(v)
    }

    fn power(&mut self) -> Result<f64, Fail> {
        let base = self.atom()?;
        if self.eat('^') { Ok(base.powf(self.signed()?)) } else { Ok(base) }
    }

    fn atom(&mut self) -> Result<f64, Fail> {
        let tok = self.toks.get(self.pos).cloned().ok_or(Fail::Syntax)?;
        self.pos += 1;
        match tok {
            Tok::Num(v) => Ok(v),
            Tok::Name(n) if self.eat('(') => {
                let f: fn(f64) -> f64 = match n.as_str() {
                    "sqrt" => f64::sqrt,
                    "abs" => f64::abs,
                    "exp" => f64::exp,
                    "ln" => f64::ln,
                    "log10" => f64::log10,
                    "sin" => f64::sin,
                    "cos" => f64::cos,
                    "tan" => f64::tan,
                    _ => return Err(Fail::Syntax),
                };
                self.deeper()?;
                let v = self.sum()?;
                self.depth -= 1;
                if self.eat(')') { Ok(f(v)) } else { Err(Fail::Syntax) }
            }
            Tok::Name(n) if n == "pi" => Ok(std::f64::consts::PI),
            Tok::Name(n) => Ok(value_of(&n)),
            Tok::Sym('(') => {
                self.deeper()?;
                let v = self.sum()?;
                self.depth -= 1;
                if self.eat(')') { Ok(v) } else { Err(Fail::Syntax) }
            }
            Tok::Sym(_) => Err(Fail::Syntax),
        }
    }
}

/// The documented lexical rules; `None` for a text with a bad character or number.
fn lex(text: &str) -> Option<Vec<Tok>> {
    let c: Vec<char> = text.chars().collect();
    let digit = |i: usize| c.get(i).is_some_and(char::is_ascii_digit);
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if c[i].is_whitespace() {
            i += 1;
        } else if digit(i) || (c[i] == '.' && digit(i + 1)) {
            let start = i;
            while digit(i) || c.get(i) == Some(&'.') {
                i += 1;
            }
            if matches!(c.get(i), Some('e' | 'E')) {
                let j = i + 1 + usize::from(matches!(c.get(i + 1), Some('+' | '-')));
                if digit(j) {
                    i = j;
                    while digit(i) {
                        i += 1;
                    }
                }
            }
            let v: f64 = c[start..i].iter().collect::<String>().parse().ok()?;
            if v.is_infinite() {
                return None;
            }
            out.push(Tok::Num(v));
        } else if c[i].is_alphabetic() || c[i] == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push(Tok::Name(c[start..i].iter().collect()));
        } else if "+-*/^()".contains(c[i]) {
            out.push(Tok::Sym(c[i]));
            i += 1;
        } else {
            return None;
        }
    }
    Some(out)
}
